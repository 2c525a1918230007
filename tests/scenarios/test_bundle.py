"""Self-contained scenarios: a bundle loads and builds its world without the disk."""

from __future__ import annotations

import json
import pickle
import shutil

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback import Plan
from wf_mujoco.scenarios import sources as bundles
from wf_mujoco.scenarios.bundle import ScenarioBundle, bundle_builtin, bundle_file, bundle_text
from wf_mujoco.sensing import PerfectState
from wf_mujoco.sim import TrueWorld, execute

# The robot's MJCF in a subdirectory; its body comes from an include (resolved from the
# main file's directory, as MuJoCo does) and carries a visual mesh from meshdir.
MAIN = """<mujoco model="slider">
  <compiler meshdir="meshes"/>
  <option integrator="RK4"/>
  <asset>
    <mesh name="badge" file="badge.obj"/>
  </asset>
  <include file="parts/cart.xml"/>
  <actuator>
    <motor name="push_x" joint="slide_x"/>
    <motor name="push_y" joint="slide_y"/>
  </actuator>
</mujoco>"""

CART = """<mujoco>
  <worldbody>
    <body name="cart" pos="0 0 0.1">
      <joint name="slide_x" type="slide" axis="1 0 0"/>
      <joint name="slide_y" type="slide" axis="0 1 0"/>
      <geom name="box" type="box" size="0.2 0.2 0.05" mass="2"/>
      <geom name="badge" type="mesh" mesh="badge" pos="0 0 0.06" density="0"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>"""

BADGE = "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"

TOML = """
[system]
name = "double-integrator"
accel_max = 1.0

[robot]
shape = "disc"
radius = 0.3

[workspace]
bounds = [0.0, 0.0, 10.0, 10.0]

[start]
state = [2.0, 2.0, 0.0, 0.0]

[goal]
center = [7.0, 7.0, 0.0, 0.0]
tolerance = [0.5, 0.5, 0.5, 0.5]

[true_world]
model = "robot/main.xml"

[true_world.adapter]
base = "cart"

[true_world.adapter.state]
q1 = "qpos:slide_x"
q2 = "qpos:slide_y"
v1 = "qvel:slide_x"
v2 = "qvel:slide_y"

[[true_world.adapter.actuators]]
name = "push_x"
action = "u1"
scale = 2.0

[[true_world.adapter.actuators]]
name = "push_y"
action = "u2"
scale = 2.0
"""

FILES = {
    "robot/main.xml": MAIN,
    "robot/parts/cart.xml": CART,
    "robot/meshes/badge.obj": BADGE,
}


class Constant(Plan):
    def __init__(self, u):
        self.u = np.asarray(u, dtype=float)

    def action(self, eta, t):
        return np.tile(self.u, (len(eta), 1))


def scenario_dir(tmp_path, files=FILES, toml=TOML):
    root = tmp_path / "scenario"
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    (root / "push.toml").write_text(toml)
    return root


def rollout(sc):
    return execute(TrueWorld(sc, seed=2), Constant([0.6, -0.3]), PerfectState(), horizon=1.0)


def one_line(call, *fragments):
    with pytest.raises(ConfigError) as info:
        call()
    message = str(info.value)
    assert "\n" not in message, message
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return message


def test_a_bundle_builds_the_same_world_after_the_files_are_gone(tmp_path):
    root = scenario_dir(tmp_path)
    from_file = scenarios.load(root / "push.toml")
    world = TrueWorld(from_file)
    expected = rollout(from_file)
    bundle = bundle_file(root / "push.toml")
    assert sorted(bundle.files) == sorted(FILES)
    shipped = bundle.to_json()
    shutil.rmtree(root)
    for b in (bundle, ScenarioBundle.from_json(shipped)):
        sc = b.load()
        assert sc.name == "push"
        assert sc.true_world.model == str(root / "robot" / "main.xml")
        again = TrueWorld(sc)
        model = again.model
        assert (model.nq, model.nbody, model.nmesh) == (world.model.nq, world.model.nbody, 1)
        np.testing.assert_array_equal(model.mesh_vert, world.model.mesh_vert)
        got = rollout(sc)
        np.testing.assert_array_equal(got.states, expected.states)
        np.testing.assert_array_equal(got.observations, expected.observations)


def test_the_digest_changes_when_an_included_file_changes(tmp_path):
    root = scenario_dir(tmp_path)
    first = bundle_file(root / "push.toml")
    assert first.digest == bundle_file(root / "push.toml").digest
    (root / "robot/parts/cart.xml").write_text(CART.replace('mass="2"', 'mass="3"'))
    second = bundle_file(root / "push.toml")
    assert second.digest != first.digest
    assert second.text == first.text
    assert second.load().true_world.mjcf != first.load().true_world.mjcf


def test_to_json_and_from_json_round_trip(tmp_path):
    bundle = bundle_file(scenario_dir(tmp_path) / "push.toml")
    back = ScenarioBundle.from_json(bundle.to_json())
    assert back == bundle and back.digest == bundle.digest and hash(back) == hash(bundle)
    assert dict(back.files) == {k: v.encode() for k, v in FILES.items()}
    assert pickle.loads(pickle.dumps(bundle)) == bundle  # shipped to Dask workers
    sc = bundle.load()
    assert pickle.loads(pickle.dumps(sc)).true_world == sc.true_world
    doc = json.loads(bundle.to_json())
    doc["text"] = doc["text"].replace("accel_max = 1.0", "accel_max = 2.0")
    one_line(lambda: ScenarioBundle.from_json(json.dumps(doc)), "altered")
    one_line(lambda: ScenarioBundle.from_json('{"format": "zip"}'), "not a scenario bundle")


@pytest.mark.parametrize(
    ("include", "fragments"),
    [
        ("../escape.xml", ["'../escape.xml'", "outside the scenario's directory"]),
        ("../../escape.xml", ["'../../escape.xml'", "outside"]),
        ("/etc/escape.xml", ["'/etc/escape.xml'", "absolute path"]),
    ],
)
def test_an_include_outside_the_scenario_directory_is_refused(tmp_path, include, fragments):
    # From robot/main.xml, "../escape.xml" is escape.xml next to the scenario: still
    # inside; "../../escape.xml" is not. The refused ones name the MJCF that says so.
    main = MAIN.replace('<include file="parts/cart.xml"/>', f'<include file="{include}"/>')
    root = scenario_dir(tmp_path, {**FILES, "robot/main.xml": main})
    (root / "escape.xml").write_text(CART)
    (tmp_path / "escape.xml").write_text(CART)
    if include == "../escape.xml":
        assert "escape.xml" in bundle_file(root / "push.toml").files
        return
    one_line(lambda: scenarios.load(root / "push.toml"), "main.xml", *fragments)


def test_an_asset_or_model_outside_the_scenario_directory_is_refused(tmp_path):
    root = scenario_dir(tmp_path, {**FILES, "robot/main.xml": MAIN.replace("meshes", "../../m")})
    one_line(lambda: bundle_file(root / "push.toml"), "meshdir='../../m'", "outside")
    main = MAIN.replace('file="badge.obj"', 'file="/tmp/badge.obj"')
    root = scenario_dir(tmp_path, {**FILES, "robot/main.xml": main})
    one_line(lambda: bundle_file(root / "push.toml"), "'/tmp/badge.obj'", "absolute")
    toml = TOML.replace('model = "robot/main.xml"', 'model = "../robot/main.xml"')
    root = scenario_dir(tmp_path, toml=toml)
    one_line(lambda: scenarios.load(root / "push.toml"), "true_world.model", "outside")


def test_a_missing_referenced_file_is_one_line(tmp_path):
    root = scenario_dir(tmp_path)
    (root / "robot/meshes/badge.obj").unlink()
    one_line(
        lambda: scenarios.load(root / "push.toml"), "main.xml", "'robot/meshes/badge.obj'",
        "does not exist",
    )  # fmt: skip


def test_what_is_read_is_bounded(tmp_path, monkeypatch):
    root = scenario_dir(tmp_path)
    monkeypatch.setattr(bundles, "MAX_FILE_BYTES", 200)
    one_line(lambda: bundle_file(root / "push.toml"), "MiB", "make it smaller")
    monkeypatch.setattr(bundles, "MAX_FILE_BYTES", 64 * 2**20)
    monkeypatch.setattr(bundles, "MAX_FILES", 2)
    one_line(lambda: bundle_file(root / "push.toml"), "more than 2 files")


def test_load_text_takes_the_files_and_bundle_text_reads_base_dir(tmp_path):
    root = scenario_dir(tmp_path)
    files = {k: v.encode() for k, v in FILES.items()}
    sc = scenarios.load_text(TOML, origin="inline.toml", files=files)
    assert sc.true_world.mjcf.files == files
    assert bundle_text(TOML, base_dir=root).files == files
    one_line(lambda: bundle_text(TOML), "no MJCF file")
    one_line(
        lambda: scenarios.load_text(TOML, files={"robot/main.xml": MAIN.encode()}),
        "'robot/parts/cart.xml'", "does not exist",
    )  # fmt: skip


def test_a_builtin_scenario_bundles_without_files():
    bundle = bundle_builtin("bug-trap")
    assert bundle.files == {} and bundle.origin == "bug-trap.toml"
    sc, ref = bundle.load(), scenarios.load("bug-trap")
    assert sc.name == ref.name and np.array_equal(sc.start, ref.start)
    with pytest.raises(ConfigError, match="unknown scenario 'nope'"):
        bundle_builtin("nope")


def test_a_symbolic_link_out_of_the_scenario_directory_is_refused(tmp_path):
    secret = tmp_path / "secret"
    secret.mkdir()
    (secret / "badge.obj").write_text(BADGE)
    (secret / "main.xml").write_text(MAIN)
    root = scenario_dir(tmp_path)
    mesh = root / "robot/meshes/badge.obj"
    mesh.unlink()
    mesh.symlink_to(secret / "badge.obj")  # a file link
    one_line(lambda: scenarios.load(root / "push.toml"), "badge.obj", "links to a file outside")
    mesh.unlink()
    shutil.rmtree(root / "robot/meshes")
    (root / "robot/meshes").symlink_to(secret, target_is_directory=True)  # a directory link
    one_line(lambda: scenarios.load(root / "push.toml"), "badge.obj", "outside")
    (root / "robot/main.xml").unlink()
    (root / "robot/main.xml").symlink_to(secret / "main.xml")  # the model itself
    one_line(lambda: scenarios.load(root / "push.toml"), "main.xml", "outside")


@pytest.mark.parametrize(
    ("old", "new", "fragments"),
    [
        ('file="badge.obj"', 'file="/etc/passwd"', ["'/etc/passwd'", "absolute"]),
        ('meshdir="meshes"', 'meshdir="/etc"', ["meshdir='/etc'", "outside"]),
        ('meshdir="meshes"', 'assetdir="../.."', ["assetdir='../..'", "outside"]),
        ('meshdir="meshes"', 'texturedir="../../t"', ["texturedir='../../t'", "outside"]),
        (
            '<mesh name="badge" file="badge.obj"/>',
            '<mesh name="badge" file="badge.obj"/><texture name="t" type="cube" '
            'fileright="../../../sky.png"/>',
            ["fileright", "outside"],
        ),
        (
            '<include file="parts/cart.xml"/>',
            '<include file="parts/cart.xml"/><include file="../../x.xml"/>',
            ["'../../x.xml'", "outside"],
        ),
        # Namespaces, which MuJoCo's parser ignores, do not hide an element from the checks.
        ('<mujoco model="slider">', '<mujoco model="slider" xmlns="urn:x">', []),
        (
            '<mujoco model="slider">\n  <compiler meshdir="meshes"/>',
            '<mujoco model="slider" xmlns="urn:x">\n  <compiler meshdir="/etc"/>',
            ["meshdir='/etc'", "outside"],
        ),
        # Text MuJoCo parses but Python's XML parser refuses (an unknown entity, text
        # after the root) cannot be checked: it is refused when it could name a file.
        ('model="slider"', 'model="a&bogus;"', ["not well-formed XML", "fix the XML"]),
        ("</mujoco>", '</mujoco><include file="/etc/passwd"/>', ["not well-formed XML"]),
    ],
)
def test_every_file_an_mjcf_names_stays_inside_the_scenario_directory(
    tmp_path, old, new, fragments
):
    assert old in MAIN
    root = scenario_dir(tmp_path, {**FILES, "robot/main.xml": MAIN.replace(old, new)})
    if not fragments:  # accepted, and MuJoCo builds the same robot
        assert scenarios.load(root / "push.toml").true_world.mjcf.files.keys() == FILES.keys()
        return
    one_line(lambda: scenarios.load(root / "push.toml"), "main.xml", *fragments)


def test_malformed_xml_that_names_no_file_is_left_to_mujocos_message(tmp_path):
    main = CART.replace("</worldbody>", "<worldbody>")  # mismatched, and names no file
    root = scenario_dir(tmp_path, {"robot/main.xml": main})
    sc = scenarios.load(root / "push.toml")
    one_line(lambda: TrueWorld(sc), "main.xml", "invalid MJCF")
