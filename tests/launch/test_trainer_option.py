"""`becca run --trainer`: the reward stage becomes the trainer, with its flags checked up front."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from launch.launchfile import LaunchError, default_spec
from launch.trainer_option import TRAINER_MODULE, TrainerChoice, use_trainer

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "world_procs/trainer/scripts/arm1d_position1.toml"


def test_web_trainer_replaces_the_reward_module_and_keeps_the_role():
    spec = default_spec("arm1d")
    use_trainer(spec, TrainerChoice("web", port=9000, period_s=0.25, world_reward=False))
    reward = spec.process("reward")
    assert reward.module == TRAINER_MODULE
    assert reward.argv() == [
        "--port", "9000", "--period-s", "0.25", "--web", "--no-world-reward",
    ]  # fmt: skip
    assert spec.validate() is spec


def test_script_trainer_has_no_page_and_no_pace():
    spec = default_spec("arm1d")
    use_trainer(spec, TrainerChoice(f"script:{SCRIPT}"))
    assert spec.process("reward").args == {
        "script": str(SCRIPT),
        "web": False,
        "period_s": 0.0,
        "world_reward": True,
    }


@pytest.mark.parametrize(
    ("choice", "match"),
    [
        (TrainerChoice("human"), "must be `web` or `script:FILE`"),
        (TrainerChoice("script:/no/such.toml"), "cannot read trainer script /no/such.toml"),
        (TrainerChoice("web", host="0.0.0.0"), "give --trainer-token SECRET"),
        (TrainerChoice("web", period_s=20.0), "--trainer-period must be between 0 and 5 s"),
        (TrainerChoice(None, port=9000), "--trainer-port need"),
        (TrainerChoice(None, world_reward=False), "--no-world-reward need"),
    ],
)
def test_bad_trainer_flags_are_refused_before_anything_starts(choice, match):
    with pytest.raises(LaunchError, match=match):
        use_trainer(default_spec("arm1d"), choice)


def test_off_loopback_with_a_token_is_allowed():
    spec = default_spec("arm1d")
    use_trainer(spec, TrainerChoice("web", host="0.0.0.0", token="s3cret"))
    assert spec.process("reward").args["token"] == "s3cret"


def test_becca_run_names_the_missing_token():
    r = subprocess.run(
        [sys.executable, "-c", "from launch.cli import main; main()", "run", "arm1d",
         "--trainer", "web", "--trainer-host", "0.0.0.0"],
        cwd=ROOT, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == 2 and "give --trainer-token SECRET" in r.stderr


def test_trainer_process_help():
    r = subprocess.run(
        [sys.executable, "-m", TRAINER_MODULE, "--help"],
        cwd=ROOT, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == 0 and "--period-s" in r.stdout and "--no-world-reward" in r.stdout


def test_a_launch_file_names_the_trainer_as_its_reward_process(tmp_path):
    from launch.launchfile import load

    path = tmp_path / "train.toml"
    path.write_text(
        '[run]\ntask = "arm1d"\n[process.world]\n[process.preprocess]\n[process.agent]\n'
        f'[process.reward]\nmodule = "{TRAINER_MODULE}"\nscript = "{SCRIPT}"\nweb = false\n'
        "period_s = 0.2\nworld_reward = false\n"
    )
    reward = load(path).process("reward")
    assert reward.module == TRAINER_MODULE
    assert reward.argv() == [
        "--script", str(SCRIPT), "--no-web", "--period-s", "0.2", "--no-world-reward",
    ]  # fmt: skip
