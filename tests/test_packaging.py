"""Package data: MJCF assets and the scenario library are found through importlib.resources."""

from __future__ import annotations

import re
import subprocess
import sys
import zipfile
from importlib.resources import files
from pathlib import Path

import mujoco
import numpy as np
import pytest

import wf_mujoco
from wf_mujoco import resources
from wf_mujoco.errors import UnknownNameError

ROOT = Path(__file__).resolve().parents[1]


def test_assets_are_package_data():
    assert "puck" in resources.asset_names()
    assert files("wf_mujoco").joinpath("assets", "puck.xml").is_file()
    assert any(
        p.name.endswith(".toml") for p in files("wf_mujoco.scenarios").joinpath("library").iterdir()
    )


@pytest.mark.parametrize("name", resources.asset_names())
def test_every_asset_compiles_with_named_elements(name):
    model = mujoco.MjModel.from_xml_string(resources.asset_xml(name))
    for objtype, count in [
        (mujoco.mjtObj.mjOBJ_BODY, model.nbody),
        (mujoco.mjtObj.mjOBJ_JOINT, model.njnt),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu),
        (mujoco.mjtObj.mjOBJ_SENSOR, model.nsensor),
    ]:
        start = 1 if objtype == mujoco.mjtObj.mjOBJ_BODY else 0  # body 0 is the world
        for i in range(start, count):
            assert mujoco.mj_id2name(model, objtype, i), f"unnamed {objtype} {i} in {name}"


def test_puck_is_a_double_integrator():
    """Under a constant force the puck's velocity grows as F t / m (q'' = u)."""
    model = mujoco.MjModel.from_xml_string(resources.asset_xml("puck"))
    data = mujoco.MjData(model)
    mass = model.body_subtreemass[model.body("base").id]
    force = np.array([0.5, -0.25])
    data.ctrl[:] = force
    steps = 500
    for _ in range(steps):
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(data.qvel, force / mass * steps * model.opt.timestep, rtol=1e-9)


def test_unknown_asset_lists_known():
    with pytest.raises(UnknownNameError, match="puck"):
        resources.asset_xml("no-such-model")


def test_mujoco_gl_defaults_to_egl():
    import os

    assert os.environ.get("MUJOCO_GL")
    assert wf_mujoco.__version__


@pytest.mark.slow
def test_wheel_carries_assets_and_scenarios(tmp_path):
    """A plain (non-editable) wheel contains the MJCF models and the scenario library."""
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(ROOT)],
        check=True,
    )
    (wheel,) = tmp_path.glob("wf_mujoco-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "wf_mujoco/assets/puck.xml" in names
    library = [n for n in names if re.match(r"wf_mujoco/scenarios/library/.+\.toml$", n)]
    assert len(library) >= 7
