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
from pathlib import Path

from schemas.errors import BeccaError

__all__ = ["CertsError", "make_certs"]

CA_DAYS = 3650
"""Validity of the CA: ten years."""
CERT_DAYS = 825
"""Validity of a machine certificate: the longest many TLS clients accept."""


class CertsError(BeccaError, RuntimeError):
    """The certificates could not be made."""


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
