"""Torque allocation to the 2n elements: operating point, accuracy inside the envelope, bounds, failures."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from idsice_core.errors import ConfigurationError, IdsiceError
from idsice_core.models import allocation as al
from idsice_core.models.aero import FlowCondition, SurfaceModel
from idsice_core.models.coordinate_frames import flow_direction_body
from idsice_core.models.faults import authority
from idsice_core.models.geometry import Configuration
from idsice_core.models.loads import sail_loads
from idsice_core.models.motor import Motor

# NRLMSIS 2.1 at 500 km, F10.7 = F10.7a = 150, Ap = 4, 2019-01-01 (environment.flow_condition),
# frozen here so that the allocation tests need no atmosphere call
FLOW_500KM = FlowCondition(dynamic_pressure_Pa=1.1685876838520009e-05, speed_ratio=7.379243531210757, wall_to_gas_temperature=0.31804359705289437)
CONFIG = Configuration()
NOMINAL = np.array([-1.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def envelope():
    """Signed-axis envelope of the healthy design (faults.authority), N m, (2, 3)."""
    return authority(CONFIG, FLOW_500KM).envelope_Nm


def test_edge_on_is_rank_two_and_the_operating_point_is_rank_three():
    # physics.md section 6: edge-on gives no pitch authority (the drag is stationary in delta)
    edge = sail_loads(CONFIG, CONFIG.mode_deltas("OF"), NOMINAL, FLOW_500KM)
    sv_edge = np.linalg.svd(edge.torque_jacobian, compute_uv=False)
    assert sv_edge[2] < 1e-12 * sv_edge[0]
    trim = al.operating_point(CONFIG)
    assert np.allclose(np.degrees(trim - np.pi / 2), [-2, -2, 2, 2, 2, 2, -2, -2])
    loads = sail_loads(CONFIG, trim, NOMINAL, FLOW_500KM)
    sv = np.linalg.svd(loads.torque_jacobian, compute_uv=False)
    assert np.abs(loads.torque_Nm).max() < 1e-12 * sv[0]  # torque-free
    assert abs(loads.force_N[1]) < 1e-12 * abs(loads.force_N[0])  # and no side force
    assert sv[0] / sv[2] < 5.0  # well conditioned: (3.5, 2.1, 1.0) e-4 N m/rad
    assert sv[2] > 9e-5


@pytest.mark.parametrize("n_sails", [2, 4, 6, 8])
def test_operating_point_has_full_rank_for_any_sail_count(n_sails):
    config = Configuration(n_sails=n_sails)
    loads = sail_loads(config, al.operating_point(config), NOMINAL, FLOW_500KM)
    sv = np.linalg.svd(loads.torque_jacobian, compute_uv=False)
    assert sv[2] > 0.1 * sv[0]
    assert np.abs(loads.torque_Nm).max() < 1e-12 * sv[0]


@settings(max_examples=60, deadline=None)
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(1e-6, 0.98))
def test_allocation_within_2_percent_inside_the_envelope(envelope, a, b, c, fraction):
    """Commands inside the convex hull of the six signed-axis extremes (up to 98 % of the way
    to its surface, from a millionth of it) are reached within 2 %, from a cold start."""
    direction = np.array([a, b, c])
    if np.abs(direction).sum() < 1e-3:
        return
    unit = direction / np.abs(direction).sum()
    command = np.where(unit >= 0, unit * envelope[0], unit * envelope[1]) * fraction
    if np.linalg.norm(command) < 1e-12:
        return
    result = al.allocate(CONFIG, FLOW_500KM, command, NOMINAL)
    assert result.converged and not result.saturated
    assert np.linalg.norm(result.residual_Nm) <= 0.02 * np.linalg.norm(command)
    # the reported torque is what the loads model gives at the returned angles
    check = sail_loads(CONFIG, result.deltas_rad, NOMINAL, FLOW_500KM)
    assert np.allclose(check.torque_Nm, result.torque_Nm, rtol=1e-9, atol=1e-15)
    assert np.allclose(result.residual_Nm, result.torque_Nm - command)


def test_a_roll_pitch_command_near_the_hull_is_reached_from_a_cold_start(envelope):
    """Found by the property above in a CI run: equal roll and pitch shares at 91 % of the hull.
    From the operating point the least-change steps ran into an angle bound and stopped with
    19 % of the command left; allocate() then goes half-way first and reaches it."""
    command = 0.5 * 0.9101785327849198 * np.array([envelope[0][0], envelope[0][1], 0.0])
    result = al.allocate(CONFIG, FLOW_500KM, command, NOMINAL)
    assert result.converged and not result.saturated
    assert np.linalg.norm(result.residual_Nm) <= 1e-3 * np.linalg.norm(command)
    check = sail_loads(CONFIG, result.deltas_rad, NOMINAL, FLOW_500KM)
    assert np.allclose(check.torque_Nm, result.torque_Nm, rtol=1e-9, atol=1e-15)


def test_envelope_matches_the_independent_maximum(envelope):
    # max_torque_numerical (issue 2) maximises each axis from scratch with L-BFGS-B
    from idsice_core.models.authority import max_torque_numerical

    best = max_torque_numerical(CONFIG, FLOW_500KM)
    assert np.all(envelope >= 0.95 * best)
    assert np.all(envelope <= 1.05 * best)


def test_beyond_the_envelope_is_reported_saturated(envelope):
    command = np.array([0.0, 0.0, 1.2 * envelope[0, 2]])
    result = al.allocate(CONFIG, FLOW_500KM, command, NOMINAL)
    assert result.saturated and not result.converged
    assert np.linalg.norm(result.residual_Nm) > 0.02 * np.linalg.norm(command)


def test_small_commands_deflect_little():
    # the paper's Table 1 commands are ~1e-6 N m: the angles stay within a degree of the trim
    result = al.allocate(CONFIG, FLOW_500KM, np.array([1e-6, -1e-6, 1e-6]), NOMINAL)
    assert result.converged
    assert np.abs(result.deltas_rad - al.operating_point(CONFIG)).max() < math.radians(1.0)


def test_warm_start_converges_at_once():
    first = al.allocate(CONFIG, FLOW_500KM, np.array([2e-6, 1e-6, -3e-6]), NOMINAL)
    again = al.allocate(CONFIG, FLOW_500KM, np.array([2e-6, 1e-6, -3e-6]), NOMINAL, previous_deltas_rad=first.deltas_rad, polish=False)
    assert again.iterations == 0 and again.converged
    assert np.allclose(again.deltas_rad, first.deltas_rad, atol=1e-6)


def test_attitude_dependent_flow():
    r1 = flow_direction_body(0.02, -0.01, 0.03)
    result = al.allocate(CONFIG, FLOW_500KM, np.array([1e-6, 2e-6, -1e-6]), r1)
    assert result.converged
    assert np.allclose(sail_loads(CONFIG, result.deltas_rad, r1, FLOW_500KM).torque_Nm, result.torque_Nm)


def test_rate_limit_and_angle_limits_hold():
    slow = Motor(rated_speed_rpm=0.05)  # 0.3 deg/s
    previous = al.operating_point(CONFIG)
    result = al.allocate(CONFIG, FLOW_500KM, np.array([0.0, 0.0, 3e-4]), NOMINAL, previous_deltas_rad=previous, motor=slow)
    travel = slow.max_travel_rad(1.0)
    assert np.abs(result.deltas_rad - previous).max() <= travel * (1 + 1e-12)
    assert result.saturated and result.at_bound.any()
    limits = al.AllocationSettings(angle_limits_rad=(math.radians(80), math.radians(100)))
    result = al.allocate(CONFIG, FLOW_500KM, np.array([0.0, 0.0, 1e-3]), NOMINAL, settings=limits)
    assert result.deltas_rad.min() >= math.radians(80) - 1e-12
    assert result.deltas_rad.max() <= math.radians(100) + 1e-12
    assert result.saturated


def test_quantised_angles_lie_on_the_motor_step():
    motor = Motor(step_deg=0.1)
    result = al.allocate(CONFIG, FLOW_500KM, np.array([5e-6, -5e-6, 5e-6]), NOMINAL, motor=motor)
    steps = np.degrees(result.deltas_rad) / 0.1
    assert np.allclose(steps, np.round(steps), atol=1e-9)
    # the residual is then of the order of the torque of one step
    jac = sail_loads(CONFIG, result.deltas_rad, NOMINAL, FLOW_500KM).torque_jacobian
    assert np.linalg.norm(result.residual_Nm) <= np.abs(jac).sum(axis=1).max() * math.radians(0.1)


def test_stuck_elements_are_held():
    stuck = (al.StuckElement(1, 2, math.radians(70.0)), al.StuckElement(3, 1, math.radians(95.0)))
    result = al.allocate(CONFIG, FLOW_500KM, np.array([3e-6, -2e-6, 4e-6]), NOMINAL, failed=stuck)
    assert result.deltas_rad[3] == math.radians(70.0)
    assert result.deltas_rad[6] == math.radians(95.0)
    assert result.converged
    assert not result.at_bound[[3, 6]].any()


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        (dict(sail=4, element=1, stuck_rad=0.0), "sail must be in [0, 3]"),
        (dict(sail=-1, element=1, stuck_rad=0.0), "sail must be an integer"),
        (dict(sail=0, element=3, stuck_rad=0.0), "element must be 1"),
        (dict(sail=0, element=1, stuck_rad=float("nan")), "stuck_rad must be finite"),
    ],
)
def test_element_index_out_of_range(kwargs, fragment):
    with pytest.raises(ConfigurationError) as info:
        failed = (al.StuckElement(**kwargs),)
        al.allocate(CONFIG, FLOW_500KM, np.zeros(3), NOMINAL, failed=failed)
    assert fragment in str(info.value)
    assert info.value.parameter.startswith("failed")


def test_bad_allocation_inputs():
    with pytest.raises(IdsiceError, match=r"torque_cmd_Nm must have shape \(3,\)"):
        al.allocate(CONFIG, FLOW_500KM, np.zeros(2), NOMINAL)
    with pytest.raises(IdsiceError, match="torque_cmd_Nm must be finite"):
        al.allocate(CONFIG, FLOW_500KM, [np.inf, 0, 0], NOMINAL)
    with pytest.raises(IdsiceError, match="flow_body must be a unit 3-vector"):
        al.allocate(CONFIG, FLOW_500KM, np.zeros(3), [1.0, 1.0, 0.0])
    with pytest.raises(IdsiceError, match="listed twice"):
        al.allocate(CONFIG, FLOW_500KM, np.zeros(3), NOMINAL, failed=(al.StuckElement(0, 1, 1.0), al.StuckElement(0, 1, 1.2)))
    with pytest.raises(IdsiceError, match="angle_limits_rad must contain the operating point"):
        al.AllocationSettings(angle_limits_rad=(1.6, 3.0))
    with pytest.raises(IdsiceError, match="previous_deltas_rad must have shape"):
        al.allocate(CONFIG, FLOW_500KM, np.zeros(3), NOMINAL, previous_deltas_rad=np.zeros(3))


def test_one_face_surface_also_allocates():
    # the paper's one-face law has a side-force jump at edge-on; the trim keeps away from it
    one_face = SurfaceModel(faces="one")
    result = al.allocate(CONFIG, FLOW_500KM, np.array([1e-6, 1e-6, 1e-6]), NOMINAL, surface=one_face)
    assert result.converged
