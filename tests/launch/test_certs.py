"""`becca certs`: the CA and each machine's certificate, made with `cryptography`, pass the checks
a TLS stack makes (rustls's, through `cryptography`'s own verifier), and keys stay private."""

from __future__ import annotations

import ipaddress

import pytest
from cryptography import x509
from cryptography.x509.verification import PolicyBuilder, Store

from launch.pki import CertsError, make_certs


def _load(path) -> x509.Certificate:
    return x509.load_pem_x509_certificate(path.read_bytes())


def test_a_machine_certificate_serves_and_connects_under_the_runs_ca(tmp_path):
    made = make_certs(tmp_path, {"robot": ["10.0.0.2", "robot.lan", "0.0.0.0"]})
    assert [p.name for p in made] == ["ca.pem", "ca.key", "robot.pem", "robot.key"]
    assert all((tmp_path / k).stat().st_mode & 0o777 == 0o600 for k in ("ca.key", "robot.key"))
    ca, cert = _load(tmp_path / "ca.pem"), _load(tmp_path / "robot.pem")
    builder = PolicyBuilder().store(Store([ca]))
    for name in ("robot", "robot.lan", "localhost"):
        server = builder.build_server_verifier(x509.DNSName(name))
        assert server.verify(cert, [])[-1] == ca  # a chain up to the CA: TLS server
    for ip in ("10.0.0.2", "127.0.0.1"):
        builder.build_server_verifier(x509.IPAddress(ipaddress.ip_address(ip))).verify(cert, [])
    client = builder.build_client_verifier().verify(cert, [])  # mutual TLS: client too
    assert client.subjects is not None
    with pytest.raises(x509.verification.VerificationError):
        builder.build_server_verifier(x509.DNSName("elsewhere")).verify(cert, [])
    name = cert.subject.get_attributes_for_oid(x509.oid.NameOID.COMMON_NAME)[0].value
    assert name == "robot"  # the router's policy reads the machine from it


def test_a_second_run_keeps_the_ca_and_refuses_a_key_that_is_not_its(tmp_path):
    make_certs(tmp_path, {"A": []})
    ca = (tmp_path / "ca.pem").read_bytes()
    assert [p.name for p in make_certs(tmp_path, {"B": []})] == ["B.pem", "B.key"]
    assert (tmp_path / "ca.pem").read_bytes() == ca
    builder = PolicyBuilder().store(Store([_load(tmp_path / "ca.pem")]))
    builder.build_client_verifier().verify(_load(tmp_path / "B.pem"), [])  # the same CA signed it
    (tmp_path / "ca.key").write_bytes((tmp_path / "A.key").read_bytes())
    with pytest.raises(CertsError, match="not the key of"):
        make_certs(tmp_path, {"C": []})
