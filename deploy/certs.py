"""A certificate authority and certificates for mutual TLS between the oracle and the hosts.

Made with the ``cryptography`` package: ECDSA P-256 keys, written as PKCS#8 PEM (what Zenoh's
rustls reads), certificates signed by a CA made for one deployment. The router's certificate
names the address hosts connect to (Zenoh checks it), and each client certificate's common name
is its ACL subject (``host-<k>``, ``operator``).
"""

from __future__ import annotations

import datetime
import ipaddress
from dataclasses import dataclass

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

#: How long the certificates of one deployment stay valid.
VALID_DAYS = 90


@dataclass(frozen=True)
class Credential:
    """One party's certificate and private key (PEM; the key PKCS#8, unencrypted)."""

    common_name: str
    certificate_pem: bytes
    key_pem: bytes


@dataclass(frozen=True)
class Authority:
    """The deployment's CA: its certificate (public) and key (kept in memory only)."""

    certificate: x509.Certificate
    key: ec.EllipticCurvePrivateKey

    @property
    def certificate_pem(self) -> bytes:
        """The CA certificate, PEM: what every party trusts."""
        return self.certificate.public_bytes(serialization.Encoding.PEM)


def _name(common_name: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common_name)])


def _validity(builder: x509.CertificateBuilder, days: int) -> x509.CertificateBuilder:
    now = datetime.datetime.now(datetime.UTC)
    # A few minutes back, so that a host whose clock is slightly behind accepts it.
    return builder.not_valid_before(now - datetime.timedelta(minutes=5)).not_valid_after(
        now + datetime.timedelta(days=days)
    )


def make_authority(common_name: str, days: int = VALID_DAYS) -> Authority:
    """A new self-signed CA that may sign end-entity certificates only."""
    key = ec.generate_private_key(ec.SECP256R1())
    usage = x509.KeyUsage(
        digital_signature=True,
        content_commitment=False,
        key_encipherment=False,
        data_encipherment=False,
        key_agreement=False,
        key_cert_sign=True,
        crl_sign=True,
        encipher_only=False,
        decipher_only=False,
    )
    builder = (
        x509.CertificateBuilder()
        .subject_name(_name(common_name))
        .issuer_name(_name(common_name))
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(usage, critical=True)
    )
    cert = _validity(builder, days).sign(key, hashes.SHA256())
    return Authority(cert, key)


def subject_alt_name(host: str) -> x509.GeneralName:
    """``host`` as a certificate name: an IP address if it is one, else a DNS name."""
    try:
        return x509.IPAddress(ipaddress.ip_address(host.strip("[]")))
    except ValueError:
        return x509.DNSName(host)


def issue(
    ca: Authority,
    common_name: str,
    *,
    server_names: tuple[str, ...] = (),
    client: bool = False,
    days: int = VALID_DAYS,
) -> Credential:
    """A certificate for ``common_name`` signed by ``ca``; with ``server_names`` (the addresses
    clients connect to) it is a server's (and with ``client`` a client's too), otherwise a
    client's."""
    key = ec.generate_private_key(ec.SECP256R1())
    purposes = [ExtendedKeyUsageOID.SERVER_AUTH] if server_names else []
    if client or not server_names:
        purposes.append(ExtendedKeyUsageOID.CLIENT_AUTH)
    builder = (
        x509.CertificateBuilder()
        .subject_name(_name(common_name))
        .issuer_name(ca.certificate.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(x509.ExtendedKeyUsage(purposes), critical=False)
    )
    if server_names:
        names = [subject_alt_name(h) for h in server_names]
        builder = builder.add_extension(x509.SubjectAlternativeName(names), critical=False)
    cert = _validity(builder, days).sign(ca.key, hashes.SHA256())
    return Credential(
        common_name,
        cert.public_bytes(serialization.Encoding.PEM),
        key.private_bytes(
            serialization.Encoding.PEM,
            serialization.PrivateFormat.PKCS8,
            serialization.NoEncryption(),
        ),
    )
