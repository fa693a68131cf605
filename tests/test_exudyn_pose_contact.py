"""The Exudyn wheelset's contact from its full 3-D pose (exudyn_models.pose_contact).

References: the 2-D table's rigid poses (the pose law must find zero gap on both wheels there, at
zero yaw), the trace-line property that the spin adds no normal velocity, and the tabulated
Exudyn model's linear critical speed (the two differ by what the 2-D table leaves out: the yaw's
second-order geometry, ~0.6 % of the yaw stiffness of the primary suspension; 0.5 % is allowed,
-0.061 % is seen).
"""

import math

import numpy as np
import pytest

import exudyn_models as ex
from exudyn_models.pose_contact import PoseProfileContact, pose_wrench
from exudyn_models.profile_contact import TableContact, table_for_case
from exudyn_models.wheelset import node_pose
from railcore.case_file import load_case
from railcore.critical_speed import find_critical_speeds
from railcore.errors import ModelError
from railcore.geometry.yawed_contact import yawed_contact


@pytest.fixture(scope="module")
def case():
    return load_case("s1002_uic60_wheelset")


@pytest.fixture(scope="module")
def pose(case):
    return PoseProfileContact(case)


def _no_force(gap, gap_t):
    return 0.0


def test_centred_reference_equals_the_table(case, pose):
    tab = TableContact(table_for_case(case))
    assert pose.z_centred == pytest.approx(tab.z_centred, abs=1e-12)
    assert pose.rolling_radius == pytest.approx(tab.rolling_radius, abs=1e-12)
    assert pose.contact_angle == pytest.approx(tab.contact_angle, abs=1e-12)


@pytest.mark.parametrize("y", [0.0, 1.5e-3, -3.0e-3, 5.5e-3])
def test_zero_gap_on_the_tables_rigid_poses(case, pose, y):
    tab = TableContact(table_for_case(case))
    z_t, phi_t = tab.rigid_pose(y)
    q = np.array([0.0, y, z_t - pose.z_centred, phi_t, 0.0, 0.0])
    left, right = pose_wrench(pose, case.creep.coefficients, _no_force, 30.0, None, q, pose.z_centred,
                              np.zeros(3), np.zeros(3))
    # the table is splined between its nodes (a 0.1 mm grid): interpolation error ~1e-9 m
    assert abs(left.gap) < 1e-8 and abs(right.gap) < 1e-8
    for s, side in ((1, left), (-1, right)):
        assert side.point[1] == pytest.approx(tab.side(y, s)[0], abs=1e-6)


def test_spin_adds_no_normal_velocity(case, pose):
    """On the trace line the wheel's normal is the rail's, so a spinning yawed wheel's contact
    point moves tangentially: gdot from the spin alone is zero at contact (to the refinement,
    1e-9 m in u). The pose is the rigid one of y = 2 mm, psi = 4 mrad (trace-line solve)."""
    p = case.wheelset.profile
    rigid = yawed_contact(p.wheel, p.rail, p.layout, 2e-3, 4e-3).contact
    q = np.array([0.0, 2e-3, rigid.z - pose.z_centred, rigid.phi, -4e-3, 0.3])
    _, R, *_ = node_pose(case, q, np.zeros(6), pose.z_centred)
    Omega = 30.0 / pose.rolling_radius
    omega = Omega * R[:, 1]
    left, right = pose_wrench(pose, case.creep.coefficients, lambda g, gt: 0.0, 30.0, None, q, pose.z_centred,
                              np.zeros(3), omega)
    G = np.array([0.0, 2e-3, rigid.z])
    for side in (left, right):
        assert abs(side.gap) < 1e-12
        v = np.cross(omega, side.point - G)
        assert abs(side.normal @ v) < 1e-9 * np.linalg.norm(v)


def test_linear_critical_speed_with_the_pose_contact(case):
    contact = ex.ContactSettings(k_n=4e10)
    table = find_critical_speeds(ex.ExudynSpeedFamily(case, contact), 60.0, 75.0, n_scan=4).critical_speed
    pose = find_critical_speeds(ex.ExudynSpeedFamily(case, contact, table="pose"), 60.0, 75.0, n_scan=4).critical_speed
    assert abs(pose.speed / table.speed - 1.0) < 5e-3
    assert abs(pose.speed / table.speed - 1.0) > 1e-5  # the yaw geometry does show
    assert math.isfinite(pose.frequency_hz)


def test_named_contact_is_checked(case):
    with pytest.raises(ModelError, match="'pose'"):
        ex.build_wheelset(case, 30.0, table="posed")
    with pytest.raises(ModelError, match="'pose'"):
        ex.build_wheelset(load_case("suspended_wheelset_exact"), 30.0, table="pose")
