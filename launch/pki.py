"""The run's CA and its machines' certificates, made with the `cryptography` package.

`cryptography` is a well-kept library and a plain dependency: no system tool is needed and every
platform gets the same files. Kept apart from the `becca certs` command so that the CLI, which
imports every command, does not load it for `becca run`.
"""

from __future__ import annotations

import datetime
import ipaddress
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from schemas.errors import BeccaError

from .auth import write_private

__all__ = ["CertsError", "make_certs"]

CA_DAYS = 3650
"""Validity of the CA: ten years."""
CERT_DAYS = 825
"""Validity of a machine certificate: the longest many TLS clients accept."""
CA_NAME = "becca run CA"
"""The CA's common name."""
CURVE = ec.SECP256R1
"""Every key is ECDSA P-256: small, fast, and taken by every TLS stack (rustls included)."""
CLOCK_SKEW = datetime.timedelta(minutes=5)
"""Certificates are valid from a little before now, so a machine whose clock is behind takes them."""
KEY_USAGES = (
    "digital_signature",
    "content_commitment",
    "key_encipherment",
    "data_encipherment",
    "key_agreement",
    "key_cert_sign",
    "crl_sign",
    "encipher_only",
    "decipher_only",
)
"""Every flag of X.509's key usage (`cryptography` wants each one said)."""
WILDCARDS = ("0.0.0.0", "::")
"""Listen-everywhere hosts: no certificate can name them."""


class CertsError(BeccaError, RuntimeError):
    """The certificates could not be made."""


def _write_key(path: Path) -> ec.EllipticCurvePrivateKey:
    """A new P-256 key, written unencrypted (PKCS#8 PEM) to `path` with mode 0600."""
    key = ec.generate_private_key(CURVE())
    pem = key.private_bytes(
        serialization.Encoding.PEM,
        serialization.PrivateFormat.PKCS8,
        serialization.NoEncryption(),
    )
    write_private(path, pem)
    return key


def _uses(*on: str) -> x509.KeyUsage:
    """A key usage extension with only the uses named `on`."""
    return x509.KeyUsage(**{use: use in on for use in KEY_USAGES})


def _names(name: str, hosts: list[str]) -> list[x509.GeneralName]:
    """The subject alternative names: localhost, 127.0.0.1, the machine name and its hosts."""
    out: list[x509.GeneralName] = []
    for h in dict.fromkeys(["localhost", "127.0.0.1", name, *hosts]):
        h = h.strip("[]")
        if h in WILDCARDS:
            continue
        try:
            out.append(x509.IPAddress(ipaddress.ip_address(h)))
        except ValueError:
            out.append(x509.DNSName(h))
    return out


def _signed(
    builder: x509.CertificateBuilder,
    subject_key: ec.EllipticCurvePrivateKey,
    issuer_key: ec.EllipticCurvePrivateKey,
    issuer: x509.Certificate | None,
    days: int,
) -> x509.Certificate:
    """`builder` valid for `days` from now, with its key identifiers, signed by `issuer_key`."""
    now = datetime.datetime.now(datetime.UTC)
    public = subject_key.public_key()
    authority = (
        x509.AuthorityKeyIdentifier.from_issuer_public_key(issuer_key.public_key())
        if issuer is None
        else x509.AuthorityKeyIdentifier.from_issuer_subject_key_identifier(
            issuer.extensions.get_extension_for_class(x509.SubjectKeyIdentifier).value
        )
    )
    return (
        builder.public_key(public)
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - CLOCK_SKEW)
        .not_valid_after(now + datetime.timedelta(days=days))
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(public), critical=False)
        .add_extension(authority, critical=False)
        .sign(issuer_key, hashes.SHA256())
    )


def _make_ca(cert: Path, key_path: Path) -> None:
    """A self-signed CA that may sign certificates (and nothing below them)."""
    key = _write_key(key_path)
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, CA_NAME)])
    builder = (
        x509.CertificateBuilder()
        .subject_name(name)
        .issuer_name(name)
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(_uses("key_cert_sign", "crl_sign"), critical=True)
    )
    cert.write_bytes(
        _signed(builder, key, key, None, CA_DAYS).public_bytes(serialization.Encoding.PEM)
    )


def _load_ca(cert: Path, key_path: Path) -> tuple[x509.Certificate, ec.EllipticCurvePrivateKey]:
    """The CA already in the folder; raises `CertsError` if its files are not a CA's pair."""
    try:
        ca = x509.load_pem_x509_certificate(cert.read_bytes())
        key = serialization.load_pem_private_key(key_path.read_bytes(), password=None)
    except ValueError as e:
        raise CertsError(f"{cert} and {key_path} are not a PEM certificate and key: {e}") from None
    if not isinstance(key, ec.EllipticCurvePrivateKey) or key.public_key() != ca.public_key():
        raise CertsError(f"{key_path} is not the key of {cert}; move both away to make a new CA")
    return ca, key


def _make_machine(
    name: str, hosts: list[str], out: Path, ca: x509.Certificate, ca_key: ec.EllipticCurvePrivateKey
) -> tuple[Path, Path]:
    """`name`'s key and its certificate for TLS server and client, signed by the CA."""
    cert, key_path = out / f"{name}.pem", out / f"{name}.key"
    key = _write_key(key_path)
    builder = (
        x509.CertificateBuilder()
        .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)]))
        .issuer_name(ca.subject)
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(_uses("digital_signature"), critical=True)
        .add_extension(
            x509.ExtendedKeyUsage(
                [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]
            ),
            critical=False,
        )
        .add_extension(x509.SubjectAlternativeName(_names(name, hosts)), critical=False)
    )
    cert.write_bytes(
        _signed(builder, key, ca_key, ca, CERT_DAYS).public_bytes(serialization.Encoding.PEM)
    )
    return cert, key_path


def make_certs(out: Path, machines: dict[str, list[str]]) -> list[Path]:
    """Writes the CA (unless present) and a certificate per machine into `out`; returns the files."""
    out.mkdir(parents=True, exist_ok=True)
    ca_cert, ca_key = out / "ca.pem", out / "ca.key"
    written: list[Path] = []
    if not (ca_cert.is_file() and ca_key.is_file()):
        _make_ca(ca_cert, ca_key)
        written += [ca_cert, ca_key]
    ca, key = _load_ca(ca_cert, ca_key)
    for name, hosts in machines.items():
        written += _make_machine(name, hosts, out, ca, key)
    return written
