"""ZenohSettings → zenoh.Config (file → flags → --cfg overrides), and flags → tyro → settings."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import tyro
import zenoh
from hypothesis import given, settings
from hypothesis import strategies as st

from agent_proc.node import AgentConfig
from launch.launchfile import default_spec
from runtime.node import NodeConfig
from runtime.zenoh_config import LOOPBACK_ANY, ZenohSettings, build_config
from world_procs.nodes.preprocess import PreprocessConfig
from world_procs.nodes.reward import RewardConfig
from world_procs.nodes.world import WorldConfig


def get(conf: zenoh.Config, key: str):
    return json.loads(conf.get_json(key))


class TestBuildConfig:
    def test_embedded_default_is_a_loopback_peer_with_multicast(self):
        conf = build_config(ZenohSettings())
        assert get(conf, "mode") == "peer"
        assert get(conf, "listen/endpoints") == [LOOPBACK_ANY] == ["tcp/127.0.0.1:0"]
        assert get(conf, "scouting/multicast/enabled") is True

    def test_endpoints_set_and_multicast_off_when_connecting(self):
        s = ZenohSettings(
            connect=("tcp/127.0.0.1:7447", "tcp/127.0.0.1:7448"), listen=("tcp/127.0.0.1:7500",)
        )
        conf = build_config(s)
        assert get(conf, "connect/endpoints") == ["tcp/127.0.0.1:7447", "tcp/127.0.0.1:7448"]
        assert get(conf, "listen/endpoints") == ["tcp/127.0.0.1:7500"]
        assert get(conf, "scouting/multicast/enabled") is False
        assert get(conf, "connect/retry")["period_init_ms"] > 0

    def test_explicit_multicast_wins(self):
        assert (
            get(
                build_config(ZenohSettings(connect=("tcp/127.0.0.1:1",), multicast=True)),
                "scouting/multicast/enabled",
            )
            is True
        )
        assert (
            get(build_config(ZenohSettings(multicast=False)), "scouting/multicast/enabled") is False
        )

    def test_client_mode_listens_nowhere_by_default(self):
        conf = build_config(ZenohSettings(mode="client", connect=("tcp/127.0.0.1:7447",)))
        assert get(conf, "mode") == "client"
        assert LOOPBACK_ANY not in get(conf, "listen/endpoints")

    def test_cfg_overrides_apply_last(self):
        s = ZenohSettings(
            connect=("tcp/127.0.0.1:7447",),
            cfg=(
                "scouting/multicast/enabled:true",
                "transport/unicast/qos/enabled:false",
                'connect/endpoints:["tcp/127.0.0.1:9999"]',
            ),
        )
        conf = build_config(s)
        assert get(conf, "scouting/multicast/enabled") is True
        assert get(conf, "transport/unicast/qos/enabled") is False
        assert get(conf, "connect/endpoints") == ["tcp/127.0.0.1:9999"]

    @pytest.mark.parametrize(
        "item",
        [
            "nocolon",
            ":true",
            "no/such/key:1",
            'mode:"bogus"',
            "transport/unicast/qos/enabled:{oops",
        ],
    )
    def test_bad_cfg_raises_value_error_naming_the_item(self, item):
        with pytest.raises(ValueError) as e:
            build_config(ZenohSettings(cfg=(item,)))
        assert repr(item) in str(e.value)

    def test_config_file_first_then_flags(self, tmp_path):
        path = tmp_path / "z.json5"
        path.write_text(
            '{ mode: "peer", listen: { endpoints: ["tcp/127.0.0.1:7600"] }, /* json5 */ scouting: { multicast: { enabled: false } } }'
        )
        conf = build_config(ZenohSettings(config_file=path))
        assert get(conf, "listen/endpoints") == ["tcp/127.0.0.1:7600"]
        assert get(conf, "scouting/multicast/enabled") is False  # the file's, untouched
        conf = build_config(
            ZenohSettings(
                config_file=path,
                connect=("tcp/127.0.0.1:7447",),
                cfg=("transport/unicast/qos/enabled:false",),
            )
        )
        assert get(conf, "connect/endpoints") == ["tcp/127.0.0.1:7447"]
        assert get(conf, "listen/endpoints") == ["tcp/127.0.0.1:7600"]
        assert get(conf, "transport/unicast/qos/enabled") is False

    def test_missing_config_file(self, tmp_path):
        with pytest.raises(ValueError, match="does not exist"):
            build_config(ZenohSettings(config_file=tmp_path / "nope.json5"))

    def test_sessions_built_from_settings_talk_on_loopback(self):
        """A listener and a connector with multicast off find each other through the endpoint."""
        from runtime.zenoh_config import free_port

        port = free_port()
        a = ZenohSettings(listen=(f"tcp/127.0.0.1:{port}",), multicast=False)
        b = ZenohSettings(connect=(f"tcp/127.0.0.1:{port}",), multicast=False)
        import threading

        got = threading.Event()
        with zenoh.open(build_config(a)) as sa, zenoh.open(build_config(b)) as sb:
            sa.declare_subscriber("test/zc/ping", lambda s: got.set())
            pub = sb.declare_publisher("test/zc/ping")
            for _ in range(100):
                pub.put(b"x")
                if got.wait(0.1):
                    break
            assert got.is_set()


ENDPOINT = st.integers(1, 65535).map(lambda p: f"tcp/127.0.0.1:{p}")
SETTINGS = st.builds(
    ZenohSettings,
    mode=st.sampled_from(["peer", "client", "router"]),
    connect=st.lists(ENDPOINT, max_size=3).map(tuple),
    listen=st.lists(ENDPOINT, max_size=2).map(tuple),
    multicast=st.none() | st.booleans(),
    config_file=st.none() | st.just(Path("/etc/zenoh/conf.json5")),
    cfg=st.lists(
        st.sampled_from(
            ["transport/unicast/qos/enabled:false", "scouting/gossip/enabled:true", 'id:"abc"']
        ),
        max_size=2,
    ).map(tuple),
    user=st.none() | st.sampled_from(["agent", "launcher-robot"]),
    passwords=st.none() | st.just(Path("/run/becca/passwords.txt")),
)


class TestToArgs:
    @pytest.mark.parametrize(
        "cls", [NodeConfig, WorldConfig, PreprocessConfig, RewardConfig, AgentConfig]
    )
    def test_default_settings_round_trip(self, cls):
        s = ZenohSettings()
        assert tyro.cli(cls, args=s.to_args()).zenoh == s

    @pytest.mark.parametrize("cls", [NodeConfig, WorldConfig, AgentConfig])
    def test_supervisor_child_settings_round_trip(self, cls):
        s = ZenohSettings(
            connect=("tcp/127.0.0.1:7447",), listen=("tcp/127.0.0.1:0",), multicast=False
        )
        cfg = tyro.cli(cls, args=["--run", "demo", *s.to_args()])
        assert cfg.zenoh == s and cfg.run == "demo"

    @settings(max_examples=40, deadline=None)
    @given(s=SETTINGS)
    def test_any_settings_round_trip(self, s):
        assert tyro.cli(NodeConfig, args=s.to_args()).zenoh == s

    def test_a_run_specs_process_flags_parse(self):
        """What the supervisor passes a child parses into the child's config."""
        spec = default_spec("grid1d", "random", 100, 5, "demo")
        spec.process("agent").args |= {"seed": 5, "internals_every": 0, "task": "grid1d"}
        s = ZenohSettings(
            connect=("tcp/127.0.0.1:7447",), listen=("tcp/127.0.0.1:0",), multicast=False
        )
        cfg = tyro.cli(
            AgentConfig, args=["--run", spec.run, *s.to_args(), *spec.process("agent").argv()]
        )
        assert (cfg.run, cfg.agent, cfg.seed, cfg.internals_every, cfg.task) == (
            "demo",
            "random",
            5,
            0,
            "grid1d",
        )
        assert cfg.zenoh == s

    def test_boolean_process_flags(self):
        from launch.launchfile import ProcessSpec

        argv = ProcessSpec("x", "m", {"flag_on": True, "flag_off": False}).argv()
        assert argv == ["--flag-on", "--no-flag-off"]


def test_a_user_reads_its_password_from_the_file_and_needs_it_there(tmp_path):
    path = tmp_path / "passwords.txt"
    path.write_text("agent:s3cret\n")
    s = ZenohSettings(mode="client", user="agent", passwords=path)
    creds = json.loads(str(build_config(s).get_json("transport/auth/usrpwd")))
    assert (creds["user"], creds["password"]) == ("agent", "s3cret")
    with pytest.raises(ValueError, match="no password for Zenoh user 'world'"):
        build_config(ZenohSettings(user="world", passwords=path))
    with pytest.raises(ValueError, match="needs --zenoh.passwords"):
        build_config(ZenohSettings(user="agent"))
