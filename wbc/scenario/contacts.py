"""The ``[contacts]`` table of a scenario: the contact schedule and the normal-force bound.

::

    [contacts]
    force_max = 120.0                 # [N] optional; default 3 × the robot's weight

    [[contacts.right_foot.phases]]
    kind = "unload"                   # unload, swing or load
    start = 1.0                       # [s]
    end = 1.5

    [[contacts.right_foot.phases]]
    kind = "swing"
    start = 1.5
    end = 5.5
    target = [0.0, 0.0, 0.0]          # [m] where the sole touches down, world axes
    rotation = [0.0, 0.0, 0.0]        # rotation vector [rad], world axes
    frame = "relative"                # relative to the lift-off pose, or "absolute"
    apex = 0.02                       # [m] above the higher end
    hold = 3.0                        # [s] at the apex

The semantics are :mod:`wbc.tasks.schedule`'s. The checks (one line naming the key): phases in
time order and not overlapping, within the run; every change of support the cycle unload →
swing → load with each phase starting where the previous ends (a swing cannot start before the
load is off, a foot cannot stay off the floor at the end); never every foot off the floor at
once; swing keys only on swings.
"""

from __future__ import annotations

from wbc.tasks.schedule import FootPhases, PhaseSpec, SwingTarget

PHASE_KINDS = ("unload", "swing", "load")
FRAMES = ("relative", "absolute")
PHASE_KEYS = ("kind", "start", "end", "target", "rotation", "frame", "apex", "hold")
SWING_KEYS = ("target", "rotation", "frame", "apex", "hold")
BEFORE = {"swing": "unload", "load": "swing"}      # the phase each kind must follow, end to start


def parse_contacts(r, raw: dict, robot, duration: float) -> tuple[tuple[FootPhases, ...], float | None]:
    """(the feet's phases in robot-description order, ``force_max`` [N] or None) of ``raw``'s
    ``[contacts]`` table (``r``: the scenario's reader)."""
    feet = tuple(f.name for f in robot.feet)
    table = r.table(raw, "contacts", "", ("force_max", *feet))
    force_max = r.number(table, "force_max", "contacts.", positive=True) if "force_max" in table else None
    out = []
    for foot in feet:
        ft = r.table(table, foot, "contacts.", ("phases",))
        if "phases" not in ft:
            continue
        path = f"contacts.{foot}.phases"
        phases: list[PhaseSpec] = []
        for k, (p, pt) in enumerate(r.table_list(ft, "phases", f"contacts.{foot}.", PHASE_KEYS,
                                                 "a list of phase tables ([[contacts.<foot>.phases]])",
                                                 "a phase table")):
            kind = r.string(pt, "kind", p, choices=PHASE_KINDS)
            start = r.number(pt, "start", p, min=0.0)
            end = r.number(pt, "end", p, max=duration)
            if not end > start:
                r.fail(f"{p}end", f"a time > start ({start})", end)
            prev = phases[-1] if phases else None
            if prev is not None and start < prev.end:
                r.fail(f"{p}start", f"a time >= the end of phase {k - 1} ({prev.end}): phases in order, "
                       "not overlapping", start)
            if kind in BEFORE and (prev is None or prev.kind != BEFORE[kind] or prev.end != start):
                r.fail(f"{p}kind", f"{kind} right after a {BEFORE[kind]} phase ending at its start ({start}): "
                       f"{'a swing starts once the load is off' if kind == 'swing' else 'a foot loads after its swing'}",
                       kind)
            if prev is not None and prev.kind in ("unload", "swing") and kind != {"unload": "swing",
                                                                                  "swing": "load"}[prev.kind]:
                r.fail(f"{p}kind", f"{'swing' if prev.kind == 'unload' else 'load'} after the {prev.kind} "
                       f"phase {k - 1}", kind)
            target = None
            if kind == "swing":
                hold = r.number(pt, "hold", p, default=0.0, min=0.0)
                if hold >= end - start:
                    r.fail(f"{p}hold", f"a time < the swing's duration ({end - start:.6g})", hold)
                target = SwingTarget(position=r.vector(pt, "target", p, 3, default=(0.0, 0.0, 0.0)),  # type: ignore[arg-type]
                                     rotation=r.vector(pt, "rotation", p, 3, default=(0.0, 0.0, 0.0)),  # type: ignore[arg-type]
                                     frame=r.string(pt, "frame", p, default="relative", choices=FRAMES),
                                     apex=r.number(pt, "apex", p, default=0.0, min=0.0), hold=hold)
            else:
                for key in SWING_KEYS:
                    if key in pt:
                        r.fail(f"{p}{key}", "a key of swing phases only", kind)
            phases.append(PhaseSpec(kind, start, end, target))
        if phases and phases[-1].kind != "load":
            last = len(phases) - 1
            r.fail(f"{path}[{last}].kind", "the last phase a load (the foot touches down before the end)",
                   phases[-1].kind)
        if phases:
            out.append(FootPhases(foot, tuple(phases)))
    _check_support(r, out, len(feet))
    return tuple(out), force_max


def _check_support(r, feet: list[FootPhases], n_feet: int) -> None:
    """Some foot is in contact at every time: never every foot in swing at once."""
    if len(feet) < n_feet:
        return
    swings = [[(p.start, p.end) for p in f.phases if p.kind == "swing"] for f in feet]
    for t0, t1 in swings[0]:
        lo, hi = t0, t1
        common = [(lo, hi)]
        for other in swings[1:]:
            common = [(max(a, c), min(b, d)) for a, b in common for c, d in other if max(a, c) < min(b, d)]
        if common:
            r.fail(f"contacts.{feet[0].foot}.phases", "at least one foot in contact at every time "
                   "(no flight phase)", f"every foot in swing from {common[0][0]} s to {common[0][1]} s")
