"""The report's words: its title (what it shows) and the "who wins what, and why" text of the
results folder's ``README.md`` (the curated ``results/``), shown beside the scoreboard it explains.

The text is the README's ``## Who wins …`` sections, rendered from the little Markdown they use
(paragraphs, ``-`` lists, pipe tables, ``**bold**``, `` `code` ``, ``[text](link)``); nothing
else of the README is shown.
"""

from __future__ import annotations

import html
import re
from pathlib import Path

WHO_WINS = re.compile(r"^## (Who wins.*)$")


def title(rows: list[dict]) -> str:
    """"wbc report: <n> scenarios × <m> controllers on <robots> (<k> runs)", from the scoreboard rows."""
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    controllers = sorted({r["controller"] for r in rows})
    robots = sorted({r.get("robot") or robot_of(r["scenario"]) for r in rows} - {""})
    what = (f"{_count(scenarios, 'scenario')} × {_count(controllers, 'controller')}"
            + (f" on {_names(robots)}" if robots else ""))
    return f"wbc report: {what} ({len(rows)} run{'s' if len(rows) != 1 else ''})"


def _count(names: list[str], word: str) -> str:
    if len(names) <= 3:
        return _names(names) or f"no {word}s"
    return f"{len(names)} {word}s"


def _names(names: list[str]) -> str:
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + (f" and {names[-1]}" if names else "")


def robot_of(scenario: str) -> str:
    """The robot of a shipped scenario ('' when the name is not one)."""
    from wbc.errors import WbcError
    from wbc.scenario import read_scenario_raw

    try:
        raw, _ = read_scenario_raw(scenario)
    except WbcError:
        return ""
    robot = raw.get("robot", "hoap2")
    return robot if isinstance(robot, str) else ""


def who_wins_markdown(results_dir: Path) -> list[tuple[str, str]]:
    """(heading, Markdown body) of every ``## Who wins …`` section of ``results_dir/README.md``."""
    path = Path(results_dir) / "README.md"
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return []
    out, current = [], None
    for line in lines:
        if line.startswith("## ") or line.startswith("# "):
            m = WHO_WINS.match(line)
            current = [m.group(1), []] if m else None
            if current:
                out.append(current)
        elif current is not None:
            current[1].append(line)
    return [(head, "\n".join(body).strip()) for head, body in out]


def _inline(text: str) -> str:
    text = html.escape(text, quote=False)
    text = re.sub(r"`([^`]+)`", r"<code>\1</code>", text)
    text = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", text)
    return re.sub(r"\[([^\]]+)\]\(([^)]+)\)", r"\1", text)


def markdown_html(md: str) -> str:
    """The Markdown subset of the results README as HTML."""
    out = []
    for block in re.split(r"\n\s*\n", md.strip()):
        lines = block.splitlines()
        if all(ln.lstrip().startswith("|") for ln in lines):
            rows = [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in lines
                    if not re.fullmatch(r"\|?[\s:|-]+\|?", ln.strip())]
            if rows:
                head = "".join(f"<th>{_inline(c)}</th>" for c in rows[0])
                body = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in rows[1:])
                out.append(f'<div class="scroll"><table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>')
        elif lines[0].startswith("- "):
            items, item = [], []
            for ln in lines:
                if ln.startswith("- ") and item:
                    items.append(" ".join(item))
                    item = []
                item.append(ln[2:] if ln.startswith("- ") else ln.strip())
            items.append(" ".join(item))
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in items) + "</ul>")
        else:
            out.append(f"<p>{_inline(' '.join(ln.strip() for ln in lines))}</p>")
    return "\n".join(out)


def who_wins_html(results_dir: Path) -> str:
    """The who-wins sections as HTML (each under its heading), '' when the folder has none."""
    sections = who_wins_markdown(results_dir)
    if not sections:
        return ""
    body = "".join(f'<h3>{_inline(head)}</h3>\n{markdown_html(md)}' for head, md in sections)
    return (f'<div class="discussion"><p class="note">From <code>{html.escape(str(Path(results_dir) / "README.md"))}'
            f"</code>, the discussion of the table above.</p>{body}</div>")
