"""`becca certs`: a certificate authority and one certificate per machine, for Zenoh TLS.

Made with the `cryptography` package (`launch/pki.py`), so no system tool is needed and every
platform gets the same files. Writes, into one folder:

    ca.pem, ca.key        the run's CA (kept if already there, so machines can be added later)
    NAME.pem, NAME.key    each machine's certificate and key (ECDSA P-256), signed by the CA

Each machine certificate is for both TLS server and client (Zenoh uses mutual TLS: every
process proves it holds a certificate of the run's CA), and names `localhost`, 127.0.0.1, the
machine name and the hosts given for it. Copy `ca.pem` and a machine's own pair to that machine;
`ca.key` stays where the certificates are made. With a launch file's [auth], the passwords too:
the router's file with every user, and one per machine with only its own (`launch.auth`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import tyro

__all__ = ["Certs"]


@dataclass
class Certs:
    """Make a CA and a certificate per machine for a TLS run (`[tls]` in the launch file).

    Writes ca.pem, ca.key and NAME.pem, NAME.key per machine into OUT (an existing CA there is
    kept). Copy ca.pem and a machine's own pair to each machine; keep ca.key private.
    """

    out: tyro.conf.Positional[Path]
    """Folder for the certificates."""
    machine: tuple[str, ...] = ()
    """Machines as NAME or NAME=HOST,HOST (hosts the certificate names besides localhost)."""
    launch: Path | None = None
    """Take the machines, and the hosts of their listen endpoints, from this launch file (with
    [tls] and a `[run] router`, also router.pem/router.key for `becca router`); with its [auth]
    table, also a password for each of its users: all of them into the file it names (the
    router's), and each machine's own users into passwords-NAME.txt beside it (that machine's)."""

    def main(self) -> int:
        """Writes the certificates (and passwords); prints their paths; returns the exit code."""
        from .launchfile import ROUTER, LaunchError, load
        from .machines import hosts_of
        from .pki import make_certs

        machines: dict[str, list[str]] = {}
        spec = None
        if self.launch is not None:
            spec = load(self.launch)
            machines = {name: hosts_of(m.listen) for name, m in spec.machines.items()}
            if spec.tls_ca is not None and spec.router:
                machines[ROUTER] = hosts_of(spec.router)  # clients check the router's name
        for item in self.machine:
            name, _, hosts = item.partition("=")
            machines[name] = [h for h in hosts.split(",") if h]
        if not machines:
            raise LaunchError("becca certs: name the machines (--machine NAME) or --launch FILE")
        for path in make_certs(self.out, machines):
            print(path)
        if spec is not None and spec.passwords is not None:
            from .auth import make_passwords

            for path in make_passwords(spec):
                print(path)
        return 0
