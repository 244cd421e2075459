"""``--robot`` and ``--list-robots`` on every command that takes them: the names, the refusals.

An unknown name is refused before anything loads, with the closest names and the arms first;
``--list-robots`` prints every name in three groups and exits 0; a listed robot that fails to
load says why, not "unknown".
"""

from __future__ import annotations

import argparse
import subprocess
import sys

import example_robot_data
import pytest

from pbsmc_apps import cli
from pbsmc_apps.commands import _robots
from pbsmc_apps.commands._robots import ARMS, BUNDLED, robot_groups, robot_listing, unknown_robot_message


def robot_commands() -> list[str]:
    """The subcommands whose parser has ``--robot`` (all those that call ``add_robot_arguments``)."""
    names = []
    for module in cli._command_modules():
        parser = argparse.ArgumentParser()
        module.add_arguments(parser)
        if any("--robot" in action.option_strings for action in parser._actions):
            names.append(module.NAME)
    return names


def test_the_commands_with_a_robot() -> None:
    assert {"check-gains", "check-model", "compare", "simulate", "tune"} <= set(robot_commands())


def test_an_unknown_robot_gets_the_closest_name_and_the_arms_first(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["simulate", "--robot", "ur55"]) == 2
    err = capsys.readouterr().err
    first, arms, last = err.splitlines()
    assert first == "pbsmc simulate: error: unknown robot 'ur55'; did you mean ur5?"
    names = arms.removeprefix("the arms: ").replace(" (bundled URDF)", "").split(", ")
    assert names[0] == "planar" and {"ur3", "ur5", "ur10", "z1", "panda", "kinova"} <= set(names)
    assert names.index("ur3") < names.index("ur5") < names.index("ur10")  # natural order
    assert not {"a1", "talos", "tiago"} & set(names)  # no quadruped, humanoid or mobile base among the arms
    assert last.startswith("pbsmc simulate --list-robots lists all 73 names")


def test_the_guess_is_case_blind_and_absent_when_nothing_is_close() -> None:
    assert unknown_robot_message("UR5").splitlines()[0] == "unknown robot 'UR5'; did you mean ur5?"
    assert unknown_robot_message("pamda", "tune").splitlines()[0] == "unknown robot 'pamda'; did you mean panda?"
    assert unknown_robot_message("zzzzzz").splitlines()[0] == "unknown robot 'zzzzzz'"
    assert unknown_robot_message("zzzzzz", "tune").splitlines()[-1].startswith("pbsmc tune --list-robots")


def test_the_arms_are_fixed_base_robots_of_example_robot_data() -> None:
    """ARMS drifts from example-robot-data: each one listed there, none with a floating base."""
    robots = example_robot_data.ROBOTS
    assert all(name in robots and not robots[name].free_flyer for name in ARMS)
    bundled, arms, others = robot_groups()
    assert bundled == ["planar"] and set(arms) == set(ARMS)
    assert sorted([*arms, *others]) == sorted(robots)


@pytest.mark.parametrize("command", robot_commands())
def test_list_robots_prints_three_groups_and_exits_0(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    """No other argument is needed, and none is checked: the listing comes first."""
    with pytest.raises(SystemExit) as stop:
        cli.main([command, "--list-robots"])
    assert stop.value.code == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    heads = [i for i, line in enumerate(lines) if not line.startswith("  ")]
    assert [lines[i].split(" (")[0] for i in heads] == [
        "bundled URDFs", "example-robot-data arms", "other example-robot-data robots"
    ]  # fmt: skip
    groups = [
        [line.split()[0] for line in lines[a + 1 : b]] for a, b in zip(heads, [*heads[1:], len(lines)], strict=True)
    ]
    assert groups == list(robot_groups())
    assert groups[1][:3] == ["asr_twodof", "bravo7_gripper", "bravo7_no_ee"] and "ur5" in groups[1]
    assert len({name for group in groups for name in group}) == len(BUNDLED) + len(example_robot_data.ROBOTS)
    default = [line.split()[0] for line in lines if line.endswith("the default")]
    assert default == [cli.build_parser().parse_args([command]).robot_default]
    assert _robots.example_robot_data_robots()["a1"].free_flyer and groups[2].count("a1") == 1


def test_list_robots_to_a_closed_pipe_is_quiet() -> None:
    """``pbsmc simulate --list-robots | head -3``: the reader leaves early; no traceback, exit 0."""
    child = subprocess.Popen(
        [sys.executable, "-m", "pbsmc_apps.cli", "simulate", "--list-robots"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    assert child.stdout is not None and child.stderr is not None
    child.stdout.close()  # before the child has started: its write meets a closed pipe
    err = child.stderr.read().decode()
    assert child.wait(timeout=60) == 0 and "Traceback" not in err, err


def test_a_listed_robot_that_fails_to_load_says_why(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A missing description package (simulated): the loader's reason, not 'unknown'."""

    def missing(name: str, *args: object, **kwargs: object) -> None:
        raise ImportError("No module named 'ur_description'")

    monkeypatch.setattr(example_robot_data, "load", missing)
    assert cli.main(["check-gains", "--robot", "ur5"]) == 2
    err = capsys.readouterr().err
    assert err == (
        "pbsmc check-gains: error: example-robot-data lists 'ur5' but could not load it: "
        "ImportError: No module named 'ur_description'\n"
    )


def test_a_floating_base_says_so_and_points_to_the_arms(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["check-gains", "--robot", "a1"]) == 2
    err = capsys.readouterr().err
    note, error = err.splitlines()
    assert (
        note == "note: 'a1' is not one of the arms this library controls (pbsmc check-gains --list-robots lists them)"
    )
    assert error.startswith("pbsmc check-gains: error: ") and "floating base" in error and "unknown" not in error


def test_the_listing_marks_the_default() -> None:
    lines = robot_listing("planar").splitlines()
    assert lines[1].split()[0] == "planar" and lines[1].endswith("(planar_2dof.urdf); the default")
    assert not any(line.endswith("the default") for line in robot_listing(None).splitlines())
    assert _robots.BUNDLED["planar"][0] == "planar_2dof.urdf"
