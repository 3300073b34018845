"""`becca certs`: a certificate authority and one certificate per machine, for Zenoh TLS.

Uses the `openssl` command (OpenSSL 1.1.1 or newer). Writes, into one folder:

    ca.pem, ca.key        the run's CA (kept if already there, so machines can be added later)
    NAME.pem, NAME.key    each machine's certificate and key (ECDSA P-256), signed by the CA

Each machine certificate is for both TLS server and client (Zenoh uses mutual TLS: every
process proves it holds a certificate of the run's CA), and names `localhost`, 127.0.0.1, the
machine name and the hosts given for it. Copy `ca.pem` and a machine's own pair to that machine;
`ca.key` stays where the certificates are made.
"""

from __future__ import annotations

import ipaddress
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import tyro

from schemas.errors import BeccaError

__all__ = ["Certs", "CertsError", "make_certs"]

CA_DAYS = 3650
"""Validity of the CA: ten years."""
CERT_DAYS = 825
"""Validity of a machine certificate: the longest many TLS clients accept."""


class CertsError(BeccaError, RuntimeError):
    """The certificates could not be made."""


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
    table, also write a password for each of its users into the file it names."""

    def main(self) -> int:
        """Writes the certificates (and passwords); prints their paths; returns the exit code."""
        from .launchfile import ROUTER, LaunchError, load
        from .machines import hosts_of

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

            print(make_passwords(spec))
        return 0


def _openssl(*args: str) -> None:
    exe = shutil.which("openssl")
    if exe is None:
        raise CertsError("`becca certs` needs the openssl command: apt-get install openssl")
    r = subprocess.run([exe, *args], capture_output=True, text=True, timeout=60)
    if r.returncode != 0:
        raise CertsError(f"openssl {args[0]} failed: {r.stderr.strip()}")


def _san(name: str, hosts: list[str]) -> str:
    entries = []
    for h in dict.fromkeys(["localhost", "127.0.0.1", name, *hosts]):
        h = h.strip("[]")
        try:
            ipaddress.ip_address(h)
            entries.append(f"IP:{h}")
        except ValueError:
            if h not in ("0.0.0.0", "::"):
                entries.append(f"DNS:{h}")
    return ",".join(entries)


def make_certs(out: Path, machines: dict[str, list[str]]) -> list[Path]:
    """Writes the CA (unless present) and a certificate per machine into `out`; returns the files."""
    out.mkdir(parents=True, exist_ok=True)
    ca, ca_key = out / "ca.pem", out / "ca.key"
    written: list[Path] = []
    if not (ca.is_file() and ca_key.is_file()):
        _openssl(
            "req", "-x509", "-new", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256",
            "-nodes", "-keyout", str(ca_key), "-out", str(ca), "-days", str(CA_DAYS),
            "-subj", "/CN=becca run CA",
            "-addext", "basicConstraints=critical,CA:TRUE",
            "-addext", "keyUsage=critical,keyCertSign,cRLSign",
        )  # fmt: skip
        ca_key.chmod(0o600)
        written += [ca, ca_key]
    with tempfile.TemporaryDirectory() as tmp:
        for name, hosts in machines.items():
            key, cert = out / f"{name}.key", out / f"{name}.pem"
            csr, ext = Path(tmp) / f"{name}.csr", Path(tmp) / f"{name}.ext"
            ext.write_text(
                "basicConstraints=critical,CA:FALSE\n"
                "keyUsage=critical,digitalSignature\n"
                "extendedKeyUsage=serverAuth,clientAuth\n"
                f"subjectAltName={_san(name, hosts)}\n"
            )
            _openssl(
                "req", "-new", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes",
                "-keyout", str(key), "-out", str(csr), "-subj", f"/CN={name}",
            )  # fmt: skip
            key.chmod(0o600)
            _openssl(
                "x509", "-req", "-in", str(csr), "-CA", str(ca), "-CAkey", str(ca_key),
                "-CAcreateserial", "-out", str(cert), "-days", str(CERT_DAYS),
                "-extfile", str(ext),
            )  # fmt: skip
            written += [cert, key]
    return written
