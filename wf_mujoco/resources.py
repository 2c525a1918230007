"""Package data: the MJCF models (``assets/``) and the built-in scenario library.

Both are found through :mod:`importlib.resources`, so they work from an installed wheel
as well as from a source checkout (where ``wf_mujoco/assets`` links to ``assets/``).
"""

from __future__ import annotations

from importlib.resources import files
from importlib.resources.abc import Traversable

from wf_mujoco.errors import UnknownNameError


def assets_dir() -> Traversable:
    """The directory of the MJCF models shipped with the package."""
    return files("wf_mujoco").joinpath("assets")


def asset_names() -> list[str]:
    """Names (file stems) of the shipped MJCF models, sorted."""
    return sorted(p.name[:-4] for p in assets_dir().iterdir() if p.name.endswith(".xml"))


def asset_xml(name: str) -> str:
    """The MJCF text of the shipped model ``name`` (e.g. ``"puck"``)."""
    path = assets_dir().joinpath(f"{name}.xml")
    if not path.is_file():
        raise UnknownNameError("asset", name, asset_names())
    return path.read_text(encoding="utf-8")
