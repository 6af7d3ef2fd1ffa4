"""``wbc robot import``: a URDF converted to MJCF + robot description with MuJoCo's compiler."""

from __future__ import annotations

from pathlib import Path

import click

from wbc.results.outputs import write_text


def import_urdf(urdf: Path | str, cfg, out_dir: Path | str, header: str = "") -> tuple[Path, Path]:
    """Write ``out_dir/<name>.xml`` and ``out_dir/<name>.toml`` converted from ``urdf``
    (:func:`wbc.model.urdf_import.convert_urdf`, checked before anything is written), atomically."""
    from wbc.model.urdf_import import convert_urdf

    files = convert_urdf(urdf, cfg, header)
    xml, toml = (write_text(Path(out_dir) / name, text) for name, text in files.items())
    return xml, toml


@click.group("robot")
def robot_group() -> None:
    """Robot descriptions: import a URDF as MJCF + description."""


@robot_group.command("import")
@click.argument("urdf", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--config", "config_path", type=click.Path(exists=True, dir_okay=False, path_type=Path), required=True,
              help="TOML with [hands.<n>] body/offset, [feet.<n>] body (sole, offset), [limbs], [postures.<n>].")
@click.option("--name", default=None, help="Robot name (default: the config's name): writes NAME.xml, NAME.toml.")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=Path("models"),
              show_default=True, help="Folder receiving NAME.xml and NAME.toml.")
@click.option("--self-collision/--no-self-collision", default=None,
              help="Let robot geoms collide with each other (default: the config's, else off).")
def robot_import_cmd(urdf: Path, config_path: Path, name: str | None, out_dir: Path, self_collision) -> None:
    """Convert URDF with MuJoCo's compiler: free joint, torque motors from the effort limits,
    primitive collision geometry, hand and sole sites, a floor; checked against Pinocchio."""
    from wbc.model.urdf_import import load_import_config, provenance

    cfg = load_import_config(config_path, name)
    if self_collision is not None:
        cfg.self_collision = self_collision
    xml, toml = import_urdf(urdf, cfg, out_dir, header=provenance(urdf))
    click.echo(f"{xml}\n{toml}")
