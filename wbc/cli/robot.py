"""``wbc robot import``: a URDF converted to MJCF + robot description with MuJoCo's compiler."""

from __future__ import annotations

from pathlib import Path

import click

from wbc.results.outputs import OutputError, check_slug, confine, write_text


def destinations(name: str, out_dir: Path | str, force: bool = False) -> tuple[Path, Path]:
    """``out_dir/<name>.xml`` and ``.toml``: both inside ``out_dir`` (symbolic links followed),
    and neither an existing file unless ``force``."""
    paths = (confine(out_dir, f"{name}.xml"), confine(out_dir, f"{name}.toml"))
    for p in paths:
        if not force and (p.exists() or p.is_symlink()):
            raise OutputError(f"{p}: exists; refused to overwrite it (give --force to replace it, or --name)")
    return paths


def import_urdf(urdf: Path | str, cfg, out_dir: Path | str, header: str = "", force: bool = False) -> tuple[Path, Path]:
    """Write ``out_dir/<name>.xml`` and ``out_dir/<name>.toml`` converted from ``urdf``
    (:func:`wbc.model.urdf_import.convert_urdf`, checked before anything is written), atomically;
    the name is a slug and existing files are refused unless ``force`` (:func:`destinations`),
    before the conversion and again before writing."""
    from wbc.model.urdf_import import convert_urdf

    check_slug(cfg.name, cfg.source, "name")
    destinations(cfg.name, out_dir, force)
    files = convert_urdf(urdf, cfg, header)
    xml_path, toml_path = destinations(cfg.name, out_dir, force)
    write_text(xml_path, files[f"{cfg.name}.xml"])
    write_text(toml_path, files[f"{cfg.name}.toml"])
    return xml_path, toml_path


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
@click.option("--force", is_flag=True, help="Replace NAME.xml and NAME.toml if they exist (refused otherwise).")
def robot_import_cmd(urdf: Path, config_path: Path, name: str | None, out_dir: Path, self_collision,
                     force: bool) -> None:
    """Convert URDF with MuJoCo's compiler: free joint, torque motors from the effort limits,
    primitive collision geometry, hand and sole sites, a floor; checked against Pinocchio."""
    from wbc.model.urdf_import import load_import_config, provenance

    if name is not None:
        check_slug(name, "--name", "NAME")
    cfg = load_import_config(config_path, name)
    if self_collision is not None:
        cfg.self_collision = self_collision
    xml, toml = import_urdf(urdf, cfg, out_dir, header=provenance(urdf), force=force)
    click.echo(f"{xml}\n{toml}")
