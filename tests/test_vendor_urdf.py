"""Vendor URDFs with placeholder links: inertial values that break a physical rule only at the
rounding level of the arm load, repaired, with one RoundingLevelInertiaWarning; larger
breaches are refused (finemotion/_loading.py)."""

from __future__ import annotations

import warnings
from typing import NamedTuple

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from helpers import smallest_pseudo_inertia_eigenvalue

import finemotion as fm
from finemotion._loading import INERTIA_TOLERANCE, example_urdf

UR5 = example_urdf("ur5").urdf

SAWYER_PLACEHOLDER = np.full((3, 3), 1e-8)
"""The inertia Rethink's Sawyer writes for its links right_l1_2, right_l2_2, right_l4_2 and
right_hand, with a mass of 1e-8 kg: all six entries 1e-8 kg m^2, principal moments (0, 0,
3e-8) kg m^2 up to rounding, so the triangle inequality is missed by 3e-8 kg m^2."""

SAWYER_REPAIRED = 1e-8 * (np.eye(3) + np.ones((3, 3)) / 3.0)
"""What the rule makes of it: moments (0, 0, 3e-8) become (1e-8, 1e-8, 2e-8) in the same
axes, ``1e-8 (1 + u u^T)`` with ``u = (1, 1, 1) / sqrt(3)``."""

TRIANGLE = "triangle inequality"


class Placeholder(NamedTuple):
    """A link added to the UR5, as a vendor adds one (Sawyer's right_l1_2: a fixed child of
    right_l1 at the same place)."""

    name: str
    parent: str
    mass: float
    inertia: np.ndarray
    joint: str = "fixed"
    origin: np.ndarray | None = None  # the joint's, in the parent link (None: identity)
    inertial_origin: np.ndarray | None = None  # the <inertial><origin> in the link


def edited_ur5(path, *links: Placeholder):
    """example-robot-data's UR5 URDF with ``links`` added through yourdfpy, written to ``path``."""
    urdf = yourdfpy.URDF.load(
        str(UR5),
        build_scene_graph=False,
        build_collision_scene_graph=False,
        load_meshes=False,
        load_collision_meshes=False,
        filename_handler=yourdfpy.filename_handler_null,
    )
    for link in links:
        urdf.robot.links.append(
            yourdfpy.Link(
                name=link.name,
                inertial=yourdfpy.Inertial(
                    origin=np.eye(4) if link.inertial_origin is None else link.inertial_origin,
                    mass=link.mass,
                    inertia=link.inertia,
                ),
            )
        )
        moving = link.joint != "fixed"
        urdf.robot.joints.append(
            yourdfpy.Joint(
                name=f"{link.name}_joint",
                type=link.joint,
                parent=link.parent,
                child=link.name,
                origin=np.eye(4) if link.origin is None else link.origin,
                axis=np.array([0.0, 0.0, 1.0]) if moving else None,
                limit=yourdfpy.Limit(effort=1.0, velocity=1.0, lower=-1.0, upper=1.0)
                if moving
                else None,
            )
        )
    yourdfpy.URDF(
        robot=urdf.robot,
        build_scene_graph=False,
        load_meshes=False,
        filename_handler=yourdfpy.filename_handler_null,
    ).write_xml_file(str(path))
    return path


def ur5_scale():
    """The UR5's scale as the rule measures it: its moving bodies' total mass [kg] and the sum
    of their principal moments [kg m^2]."""
    model = pin.buildModelFromUrdf(str(UR5))
    bodies = [model.inertias[j] for j in range(1, model.njoints)]
    mass = sum(body.mass for body in bodies)
    moments = sum(np.abs(np.linalg.eigvalsh(body.inertia)).sum() for body in bodies)
    return mass, moments


def load_warned(path, **options):
    """The arm and the one warning its loading gave, which must be a rounding-level one."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        arm = fm.Robot.from_urdf(path, "tool0", **options)
    assert [type(w.message) for w in caught] == [fm.RoundingLevelInertiaWarning]
    return arm, caught[0].message


def load_quiet(path, **options):
    """The arm, loaded without any warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return fm.Robot.from_urdf(path, "tool0", **options)


def test_a_sawyer_placeholder_link_loads_repaired_with_one_warning(tmp_path):
    dummy = Placeholder("forearm_link_2", "forearm_link", 1e-8, SAWYER_PLACEHOLDER)
    arm, warning = load_warned(edited_ur5(tmp_path / "sawyer_like.urdf", dummy))
    assert warning.links == ("forearm_link_2",)
    [(link, rule, size)] = warning.violations
    assert link == "forearm_link_2"
    assert TRIANGLE in rule
    # 3e-8 less the two zero moments, which eigh finds to within ~eps * 3e-8.
    assert size == pytest.approx(3e-8, rel=1e-9)
    assert warning.source == str(tmp_path / "sawyer_like.urdf")
    message = str(warning)
    assert "link 'forearm_link_2' (moved by joint 'elbow_joint')" in message
    assert "missed by 3e-08 kg m^2" in message
    assert "-> [1e-08, 1e-08, 2e-08] kg m^2" in message
    # The arm is physical for the rest of the library.
    assert np.linalg.eigvalsh(arm.mass_matrix(arm.reference_configuration))[0] > 0.0
    assert smallest_pseudo_inertia_eigenvalue(arm.parameters, arm.nv) > 0.0
    # Written back, the repaired arm is a URDF that loads without a word.
    load_quiet(arm.to_urdf(tmp_path / "written.urdf"))


@pytest.mark.parametrize("locked", [{}, {"wrist_3_joint": 0.7}])
def test_the_repaired_model_is_pinocchios_model_of_the_repaired_values(tmp_path, locked):
    # Off the joint frame, turned, and (when wrist_3 is locked) merged into another body.
    origin = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 1.1), np.array([0.01, 0.02, 0.05]))
    inertial = pin.SE3(pin.rpy.rpyToMatrix(-0.5, 0.4, 0.2), np.array([0.001, 0.0, 0.002]))
    placed = {"origin": origin.homogeneous, "inertial_origin": inertial.homogeneous}
    written = Placeholder("wrist_3_link_2", "wrist_3_link", 1e-8, SAWYER_PLACEHOLDER, **placed)
    repaired = written._replace(inertia=SAWYER_REPAIRED)
    arm, _ = load_warned(edited_ur5(tmp_path / "written.urdf", written), locked_joints=locked)
    expected = load_quiet(edited_ur5(tmp_path / "repaired.urdf", repaired), locked_joints=locked)
    # The repair moves entries of the body's inertia by 1e-8 / 3 kg m^2 or more; summing values
    # of at most ~10 rounds at ~1e-15.
    np.testing.assert_allclose(arm.parameters, expected.parameters, rtol=0.0, atol=1e-12)


def test_every_placeholder_is_named_in_one_warning(tmp_path):
    dummies = [
        Placeholder("upper_arm_link_2", "upper_arm_link", 1e-8, SAWYER_PLACEHOLDER),
        Placeholder("forearm_link_2", "forearm_link", 1e-8, SAWYER_PLACEHOLDER),
    ]
    _, warning = load_warned(edited_ur5(tmp_path / "two.urdf", *dummies))
    assert set(warning.links) == {"upper_arm_link_2", "forearm_link_2"}
    assert len(warning.violations) == 2


def test_a_placeholder_that_is_a_moving_body_of_its_own_loads_positive_definite(tmp_path):
    dummy = Placeholder("spinner", "wrist_3_link", 1e-8, SAWYER_PLACEHOLDER, joint="revolute")
    arm, warning = load_warned(edited_ur5(tmp_path / "spinner.urdf", dummy))
    assert warning.links == ("spinner",)
    assert arm.nv == 7
    body = arm.model.inertias[7]
    np.testing.assert_allclose(
        np.linalg.eigvalsh(body.inertia), [1e-8, 1e-8, 2e-8], rtol=0.0, atol=1e-20
    )


@pytest.mark.parametrize(("fraction", "loads"), [(0.9, True), (1.1, False)])
def test_an_inertia_loads_up_to_the_tolerance_of_the_arm_and_no_further(tmp_path, fraction, loads):
    # A massless link with moments (0, 0, v) misses the triangle inequality by v and adds v
    # to the arm's summed moments S0: it loads while v <= INERTIA_TOLERANCE (S0 + v).
    _, moments = ur5_scale()
    v = fraction * INERTIA_TOLERANCE * moments
    dummy = Placeholder("forearm_link_2", "forearm_link", 0.0, np.diag([0.0, 0.0, v]))
    path = edited_ur5(tmp_path / "edge.urdf", dummy)
    if loads:
        _, warning = load_warned(path)
        [(link, rule, size)] = warning.violations
        assert link == "forearm_link_2"
        assert TRIANGLE in rule
        assert size == pytest.approx(v, rel=1e-12)  # eigh of a diagonal matrix, to ~eps
        assert warning.inertia_tolerance == pytest.approx(INERTIA_TOLERANCE * (moments + v))
        return
    with pytest.raises(fm.NonPhysicalModelError) as info:
        fm.Robot.from_urdf(path, "tool0")
    assert (info.value.link, info.value.joint) == ("forearm_link_2", "elbow_joint")
    assert TRIANGLE in info.value.rule


@pytest.mark.parametrize(("fraction", "loads"), [(1e-30, True), (0.9, True), (1.1, False)])
def test_a_negative_mass_loads_up_to_the_tolerance_of_the_arm_and_no_further(
    tmp_path, fraction, loads
):
    # A link of mass -m takes m off the arm's total mass M0: it loads while
    # m <= INERTIA_TOLERANCE (M0 - m).
    total, _ = ur5_scale()
    m = fraction * INERTIA_TOLERANCE * total
    dummy = Placeholder("forearm_link_2", "forearm_link", -m, np.zeros((3, 3)))
    path = edited_ur5(tmp_path / "edge.urdf", dummy)
    if loads:
        arm, warning = load_warned(path)
        [(link, rule, size)] = warning.violations
        assert (link, size) == ("forearm_link_2", m)
        assert "mass must be a finite number >= 0" in rule
        assert f"mass {-m:.6g} -> 0 kg" in str(warning)
        assert arm.total_mass == pytest.approx(total, rel=1e-14)  # the link weighs 0 now
        return
    with pytest.raises(fm.NonPhysicalModelError, match="mass must be a finite number >= 0"):
        fm.Robot.from_urdf(path, "tool0")


@pytest.mark.parametrize(
    ("mass", "inertia", "rule"),
    [
        (1.0, np.diag([-1e-3, 1e-2, 1e-2]), "positive semi-definite"),
        (1.0, np.diag([0.01, 0.01, 0.022]), TRIANGLE),  # the triangle broken by 10 %
        # Sawyer's Gazebo variant of right_hand: 10 g with all six entries 0.01 kg m^2,
        # the triangle inequality missed by 0.03 kg m^2.
        (0.01, np.full((3, 3), 0.01), TRIANGLE),
    ],
)
def test_gross_breaches_are_still_refused_naming_the_link(tmp_path, mass, inertia, rule):
    dummy = Placeholder("forearm_link_2", "forearm_link", mass, inertia)
    with pytest.raises(fm.NonPhysicalModelError) as info:
        fm.Robot.from_urdf(edited_ur5(tmp_path / "gross.urdf", dummy), "tool0")
    assert (info.value.link, info.value.joint) == ("forearm_link_2", "elbow_joint")
    assert rule in info.value.rule
    assert str(info.value).startswith("link 'forearm_link_2' (moved by joint 'elbow_joint'): ")


def test_rounding_noise_within_a_links_own_tolerance_passes_unremarked(tmp_path):
    # -1e-20 kg m^2 is far inside INERTIA_TOLERANCE of the link's own 0.02 kg m^2.
    dummy = Placeholder("forearm_link_2", "forearm_link", 1.0, np.diag([-1e-20, 0.01, 0.01]))
    path = edited_ur5(tmp_path / "noise.urdf", dummy)
    arm = load_quiet(path)
    np.testing.assert_array_equal(
        arm.parameters, fm.model_parameters(pin.buildModelFromUrdf(str(path)))
    )
