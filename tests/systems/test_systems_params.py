"""Parameter validation, the registry, and wrap_angle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from wf_mujoco.errors import ConfigError
from wf_mujoco.systems import make, names, parameters, register, wrap_angle


@pytest.mark.parametrize(
    ("name", "params", "named"),
    [
        ("simple-car", {"wheelbase": 0.0}, "wheelbase"),
        ("simple-car", {"wheelbase": -1.0}, "wheelbase"),
        ("simple-car", {"speed_min": 1.0, "speed_max": 1.0}, "speed_max"),
        ("simple-car", {"speed_min": math.nan}, "speed_min"),
        ("dubins", {"phi_max": math.pi / 2}, "phi_max"),
        ("reeds-shepp", {"phi_max": 0.0}, "phi_max"),
        ("reeds-shepp", {"wheelbase": "long"}, "wheelbase"),
        ("diff-drive", {"wheel_radius": 0.0}, "wheel_radius"),
        ("diff-drive", {"axle_length": math.inf}, "axle_length"),
        ("diff-drive", {"wheel_speed_max": -2.0}, "wheel_speed_max"),
        ("double-integrator", {"dim": 0}, "dim"),
        ("double-integrator", {"dim": 2.5}, "dim"),
        ("double-integrator", {"accel_max": 0.0}, "accel_max"),
        ("double-integrator", {"speed_max": -1.0}, "speed_max"),
        ("lander", {"mass": 0.0}, "mass"),
        ("lander", {"thrust_up": True}, "thrust_up"),
        ("lander", {"gravity": -1.62}, "gravity"),
        ("car-trailers", {"num_trailers": 0}, "num_trailers"),
        ("car-trailers", {"num_trailers": 2, "hitch_lengths": [1.0]}, "hitch_lengths"),
        ("car-trailers", {"hitch_lengths": [-1.0]}, r"hitch_lengths\[0\]"),
        ("car-trailers", {"hitch_lengths": 1.0}, "hitch_lengths"),
        ("car-trailers", {"phi_max": 2.0}, "phi_max"),
    ],
)
def test_bad_parameter_is_named_with_its_range(name, params, named):
    with pytest.raises(ConfigError, match=rf"{named}.*(choose|give)"):
        make(name, **params)


def test_phi_max_message_states_the_range():
    with pytest.raises(ConfigError) as info:
        make("dubins", phi_max=1.7)
    assert "phi_max=1.7" in str(info.value) and "0 < phi_max < 1.5708" in str(info.value)


def test_params_record_the_values_used():
    car = make("simple-car", wheelbase=2, phi_max=0.4)
    assert car.params == {"wheelbase": 2.0, "phi_max": 0.4, "speed_min": -1.0, "speed_max": 1.0}
    car.params["wheelbase"] = 7.0  # a copy: the system is unchanged
    assert car.wheelbase == 2.0
    trailers = make("car-trailers", num_trailers=2)
    assert trailers.params["hitch_lengths"] == (1.0, 1.0)


def test_parameters_lists_constructor_defaults():
    assert parameters("dubins") == {"wheelbase": 1.0, "phi_max": 0.5}
    assert parameters("lander")["gravity"] == 1.62


def test_register_refuses_a_taken_name_and_changes_nothing():
    lander = type(make("lander"))
    with pytest.raises(ValueError, match="already registered"):
        register("dubins")(lander)
    assert lander.name == "lander" and "thrusters" in lander.tags


def test_names_by_tag():
    assert names("kinodynamic") == ["double-integrator", "lander"]
    assert set(names("kinematic")) == set(names()) - {"double-integrator", "lander"}


def test_bounds_are_read_only():
    car = make("dubins")
    with pytest.raises(ValueError):
        car.action_upper[0] = 5.0


# ------------------------------------------------------------------- wrap_angle

angles = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


@given(angles)
def test_wrap_angle_lands_in_half_open_interval(a):
    w = wrap_angle(a)
    assert isinstance(w, float)
    assert -math.pi < w <= math.pi


@given(angles)
def test_wrap_angle_is_idempotent(a):
    w = wrap_angle(a)
    assert wrap_angle(w) == w


@given(angles)
def test_wrap_angle_shifts_by_whole_turns(a):
    turns = (wrap_angle(a) - a) / (2 * math.pi)
    assert abs(turns - round(turns)) < 1e-9 * max(1.0, abs(a))


def test_wrap_angle_endpoints_and_arrays():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    assert wrap_angle(0.0) == 0.0
    out = wrap_angle(np.array([[2 * math.pi, -0.5], [7.0, -7.0]]))
    assert out.shape == (2, 2)
    np.testing.assert_allclose(out, [[0.0, -0.5], [7.0 - 2 * math.pi, -7.0 + 2 * math.pi]])
    assert np.isnan(wrap_angle(math.nan))


def test_system_wrap_touches_only_angles():
    car = make("car-trailers")
    x = np.array([10.0, -10.0, 4.0, -4.0])
    np.testing.assert_allclose(car.wrap(x), [10.0, -10.0, 4.0 - 2 * math.pi, -4.0 + 2 * math.pi])
    lander = make("lander")
    np.testing.assert_array_equal(lander.wrap([10.0, 10.0, 10.0, 10.0]), [10.0] * 4)
