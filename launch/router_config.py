"""The settings of `becca router --launch FILE`, generated from the launch file.

With [tls] the router listens on tls/ endpoints with its own certificate from `becca certs`
(`router.pem` beside the CA: common name `router`, naming the hosts of `[run] router`, which
every client checks) and lets in only sessions that show a certificate of the run's CA. With
[auth] it also accepts only the run's users and drops each one's messages under another
process's keys (see `launch.auth`).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from runtime.zenoh_config import ZenohSettings

from .auth import router_auth
from .launchfile import ROUTER, LaunchError, RunSpec
from .machines import tls_cfg

__all__ = ["router_settings"]


def router_settings(spec: RunSpec, settings: ZenohSettings) -> ZenohSettings:
    """The router's `settings` plus the run's TLS certificate, users and access policy."""
    if spec.tls_ca is None and spec.passwords is None:
        raise LaunchError(
            f"{spec.source}: `becca router --launch` needs an [auth] table"
            ' (passwords = "certs/passwords.txt") or a [tls] table (ca = "certs/ca.pem")'
        )
    items: tuple[str, ...] = ()
    if spec.tls_ca is not None:
        plain = [ep for ep in (*settings.listen, *settings.connect) if not ep.startswith("tls/")]
        if plain:
            raise LaunchError(
                f"{spec.source} has [tls], so the router's endpoints must be tls/HOST:PORT"
                f" (as [run] router names them); got {plain}"
            )
        certs = Path(spec.tls_ca).parent
        items += tls_cfg(spec, ROUTER, str(certs / f"{ROUTER}.pem"), str(certs / f"{ROUTER}.key"))
    return replace(settings, cfg=(*settings.cfg, *items, *router_auth(spec)))
