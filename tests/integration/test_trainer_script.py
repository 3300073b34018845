"""`becca run --trainer script:FILE`: the scripted clicks are the run's rewards, step for step."""

from __future__ import annotations

import hashlib
import struct

from world_procs.trainer.clicks import ACTIONS, CLICK_STEPS, DECAY

STEPS = 60
CLICKS = {10: "reward", 11: "reward", 30: "punish", 31: "reward"}


def test_scripted_clicks_alone_give_the_run_its_rewards(becca, tmp_path):
    script = tmp_path / "clicks.toml"
    script.write_text(
        "".join(f'[[click]]\nstep = {k}\naction = "{a}"\n' for k, a in CLICKS.items())
    )
    run = becca(
        ["run", "grid1d", "--agent", "random", "--steps", str(STEPS), "--trainer",
         f"script:{script}", "--no-world-reward", "--json", "--no-progress", "--quiet"]
    )  # fmt: skip
    assert run.wait(60) == 0, run.stderr
    summary = run.summary()
    expected = [
        min(1.0, max(-1.0, sum(
            ACTIONS[a] * DECAY ** (k - c) for c, a in CLICKS.items() if 0 <= k - c < CLICK_STEPS
        )))
        for k in range(STEPS)
    ]  # fmt: skip
    assert expected[11] == 1.0 and expected[31] == 0.5  # 1 + 0.5 clipped; -0.5 + 1
    digest = hashlib.sha256(b"".join(struct.pack("<d", r) for r in expected)).hexdigest()
    assert summary["reward_digest"] == digest
    assert summary["trainer"]["clicks"] == {"reward": 3, "punish": 1}
    assert summary["trainer"]["rule_held_last_quarter"] is None  # no rule in this script
