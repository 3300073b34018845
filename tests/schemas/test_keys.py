import pytest
import zenoh

from schemas.keys import ROOT, RunKeys, validate_name


def test_streams_of_a_run():
    k = RunKeys("demo")
    assert ROOT == "becca"
    assert k.prefix == "becca/demo"
    assert k.obs == "becca/demo/world/obs"
    assert k.sensors == "becca/demo/preprocess/sensors"
    assert k.reward == "becca/demo/reward/reward"
    assert k.action == "becca/demo/agent/action"
    assert k.command == "becca/demo/preprocess/command"
    assert k.control == "becca/demo/supervisor/control"
    assert k.checkpoint == "becca/demo/agent/checkpoint"
    assert k.interface == "becca/demo/preprocess/interface"
    assert k.stats("world") == "becca/demo/world/stats"
    assert k.stream("agent", "internals") == "becca/demo/agent/internals"


def test_liveliness_and_selectors():
    k = RunKeys("r-1.b_2")
    assert k.alive("agent") == "becca/r-1.b_2/@alive/agent"
    assert k.all_alive == "becca/r-1.b_2/@alive/*"
    assert k.all_stats == "becca/r-1.b_2/*/stats"
    assert k.process_of_alive(k.alive("preprocess")) == "preprocess"


def test_every_key_is_a_valid_zenoh_key_expression():
    k = RunKeys("demo")
    keys = [
        k.obs,
        k.sensors,
        k.reward,
        k.action,
        k.command,
        k.control,
        k.checkpoint,
        k.stats("world"),
        k.alive("agent"),
        k.all_alive,
        k.all_stats,
    ]
    for key in keys:
        assert str(zenoh.KeyExpr(key)) == key
    assert zenoh.KeyExpr(k.all_stats).intersects(zenoh.KeyExpr(k.stats("reward")))
    assert zenoh.KeyExpr(k.all_alive).intersects(zenoh.KeyExpr(k.alive("world")))
    assert not zenoh.KeyExpr(RunKeys("other").all_stats).intersects(
        zenoh.KeyExpr(k.stats("reward"))
    )


@pytest.mark.parametrize("name", ["demo", "grid1d-a1b2c3", "A.b_c-9", "x"])
def test_good_names_accepted(name):
    assert validate_name("run", name) == name
    assert RunKeys(name).run == name


@pytest.mark.parametrize(
    "name", ["", "a/b", "a*", "**", "a$b", "a#b", "a?b", "a b", "démo", "a\tb", "\n"]
)
def test_bad_run_names_rejected(name):
    with pytest.raises(ValueError, match="run name"):
        RunKeys(name)


@pytest.mark.parametrize("name", ["demo\n", "agent\n"])
def test_trailing_newline_rejected(name):
    with pytest.raises(ValueError):
        validate_name("run", name)


def test_bad_process_and_stream_names_rejected():
    k = RunKeys("demo")
    with pytest.raises(ValueError, match="process name 'a/b'"):
        k.stream("a/b", "obs")
    with pytest.raises(ValueError, match="stream name 'o\\*'"):
        k.stream("world", "o*")
    with pytest.raises(ValueError, match="process name"):
        k.alive("*")
    with pytest.raises(ValueError, match="process name"):
        k.stats("")
