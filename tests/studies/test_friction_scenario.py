"""The campaign's "Coulomb + armature" scenario: the per-arm table, the plant it builds, a short run, the report."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from conftest import load_arm

from pbsmc_apps.studies import campaign
from pbsmc_apps.studies.campaign import joint_friction as jf
from pbsmc_apps.studies.campaign.report import _report_text
from pbsmc_robot.simulation.friction import joint_friction


@pytest.fixture(scope="module")
def planar_setup() -> campaign.CampaignSetup:
    return campaign.with_duration(campaign.default_setup(load_arm("planar")), 0.5)


def test_the_scenario_is_in_the_full_set_only() -> None:
    assert campaign.FRICTION_SCENARIO in campaign.FULL_SCENARIOS
    assert campaign.FRICTION_SCENARIO not in campaign.QUICK_SCENARIOS  # 3 to 5x an exact run's cost
    assert campaign.FRICTION_SCENARIO.name == jf.SCENARIO_NAME == "Coulomb + armature"


def test_the_scenario_plant_carries_the_table_friction_and_armature(planar_setup) -> None:
    values = jf.arm_friction(planar_setup.robot)
    assert values.coulomb == (0.5, 0.5) and values.static == (0.6, 0.6) and values.armature == (0.033, 0.033)
    plant = campaign.FRICTION_SCENARIO.plant(planar_setup)
    assert plant is not None
    friction = joint_friction(plant)
    assert friction is not None
    np.testing.assert_array_equal(friction.coulomb, values.coulomb)
    np.testing.assert_array_equal(friction.static, values.static)
    np.testing.assert_array_equal(friction.stribeck_velocity, values.stribeck_velocity)
    np.testing.assert_array_equal(plant.model.armature, values.armature)
    np.testing.assert_array_equal(plant.model.friction, values.coulomb)
    # the rest of the plant is the nominal's, and the controllers' model is untouched
    np.testing.assert_array_equal(plant.damping, planar_setup.robot.damping)
    assert sum(i.mass for i in plant.model.inertias) == sum(i.mass for i in planar_setup.robot.model.inertias)
    assert not np.any(planar_setup.robot.model.armature) and joint_friction(planar_setup.robot) is None
    assert campaign.Scenario("exact").plant(planar_setup) is None


def test_panda_and_ur5_values_come_from_their_sources() -> None:
    panda = jf.arm_friction(load_arm("panda"))
    phi1 = (0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489)  # Gaz et al. 2019
    assert panda.coulomb == pytest.approx([p / 2 for p in phi1]) and panda.static == panda.coulomb
    assert panda.armature == (0.1,) * 7 and "Gaz" in panda.source and "generic" not in panda.source
    ur5 = jf.arm_friction(load_arm("ur5"))
    assert ur5.armature == pytest.approx([101**2 * 6.4e-5] * 3 + [101**2 * 1.2e-5] * 3)
    assert ur5.coulomb == pytest.approx([7.5, 7.5, 7.5, 1.4, 1.4, 1.4])  # the generic rule, assumed
    assert ur5.static == pytest.approx([1.2 * f for f in ur5.coulomb])
    assert ur5.source == jf.SOURCES["ur5"]  # Clochiatti et al.'s rotor inertias; the generic rule's friction, assumed


def test_an_arm_without_a_table_gets_the_generic_rule() -> None:
    ur10 = jf.arm_friction(load_arm("ur10"))
    assert ur10.source == jf.GENERIC_SOURCE
    assert ur10.coulomb == pytest.approx([16.5, 16.5, 7.5, 2.7, 2.7, 2.7])  # 5% of 330/330/150/54/54/54 N m
    assert ur10.armature == pytest.approx([0.33, 0.33, 0.15, 0.054, 0.054, 0.054])  # 100 * 1e-5 * effort
    assert jf.generic_joint(30.0, urdf_friction=2.0).coulomb == 2.0  # a URDF <dynamics friction> wins
    assert jf.generic_joint(float("inf")) == jf.JointValues(0.0, 0.0, jf.GENERIC_STRIBECK_VELOCITY, 0.0)


def test_a_short_campaign_of_the_scenario_completes_and_the_report_describes_it(planar_setup) -> None:
    controllers = ["computed torque", "PBSMC r=1 s=2 implicit"]
    scenarios = [campaign.Scenario("exact"), campaign.FRICTION_SCENARIO]
    with ThreadPoolExecutor(2) as pool:
        result = campaign.run_campaign(planar_setup, controllers, scenarios, executor=pool, progress=False)
    rows = [r for r in result.records if r.scenario == jf.SCENARIO_NAME]
    assert len(rows) == 2 and all(r.status == "ok" and np.isfinite(r.rmse) for r in rows)
    exact = {r.controller: r.rmse for r in result.records if r.scenario == "exact"}
    # the model error shows: computed torque, whose stiffness is M's, sticks against 0.6 N m of breakaway
    ct = next(r for r in rows if r.controller == "computed torque")
    assert ct.rmse > 10 * exact["computed torque"]
    text = _report_text(result, None, "planar")
    assert all(line in text.splitlines() for line in jf.report_lines(result))  # the scenario's paragraph, whole
    values = jf.arm_friction(planar_setup.robot)  # the values and the source the paragraph states
    assert (values.coulomb, values.armature, values.source) == ((0.5, 0.5), (0.033, 0.033), jf.SOURCES["planar"])
    assert jf.report_lines(campaign.CampaignResult(result.records[:0], planar_setup)) == []
