"""Bearer token and TLS against a real server process and a real Python client: no token, wrong
token, right token, a rotated token, TLS and mutual TLS with certificates made here (openssl CLI),
and the token kept out of every log line."""
import os
import subprocess

import grpc
import pytest

from conftest import ARMCTL, CONFIG, SERVER_BIN, Server

TOKEN = "tok-" + "3f9c1a7e5b2d4c6e8a0b1d3f5e7c9a1b"
OTHER_TOKEN = "tok-" + "0000111122223333444455556666777788"


def write_token(path, token):
    path.write_text(token + "\n")
    path.chmod(0o600)
    return str(path)


def call_ik(address, **client_options):
    from armplan import ArmPlannerClient
    with ArmPlannerClient(address, timeout_s=5.0, **client_options) as c:
        return c.ik(0.25, 0.0, 0.05)


def code_of(address, **client_options):
    from armplan import ArmplanError
    try:
        call_ik(address, **client_options)
        return "OK"
    except ArmplanError as e:
        return e.code


@pytest.fixture(scope="module")
def token_server(tmp_path_factory):
    token_file = write_token(tmp_path_factory.mktemp("auth") / "token", TOKEN)
    s = Server("--auth-token-file", token_file)
    s.token_file = token_file
    yield s
    s.stop()


def test_no_token_is_unauthenticated(token_server):
    from armplan import ArmplanError
    with pytest.raises(ArmplanError) as e:
        call_ik(token_server.address)
    assert e.value.code == "UNAUTHENTICATED"
    assert "expected metadata 'authorization: Bearer <token>'" in e.value.details
    assert "/armplan.v1.ArmPlanner/ComputeIk" in e.value.details


def test_wrong_token_is_unauthenticated_and_not_echoed(token_server):
    from armplan import ArmplanError
    with pytest.raises(ArmplanError) as e:
        call_ik(token_server.address, token=OTHER_TOKEN)
    assert e.value.code == "UNAUTHENTICATED"
    assert OTHER_TOKEN not in e.value.details and TOKEN not in e.value.details


def test_a_prefix_of_the_token_is_refused(token_server):
    assert code_of(token_server.address, token=TOKEN[:-1]) == "UNAUTHENTICATED"
    assert code_of(token_server.address, token=TOKEN + "x") == "UNAUTHENTICATED"


def test_right_token_is_served(token_server):
    r = call_ik(token_server.address, token=TOKEN)
    assert len(r.solutions) >= 1


def test_refused_call_is_not_validated(token_server):
    """A NaN target would be INVALID_ARGUMENT; refused first, the handler never looks at it."""
    from armplan import ArmPlannerClient, ArmplanError
    with ArmPlannerClient(token_server.address, timeout_s=5.0) as c:
        with pytest.raises(ArmplanError) as e:
            c.ik(float("nan"), 0.0, 0.0)
    assert e.value.code == "UNAUTHENTICATED"
    with ArmPlannerClient(token_server.address, timeout_s=5.0, token=TOKEN) as c:
        with pytest.raises(ArmplanError) as e:
            c.ik(float("nan"), 0.0, 0.0)
    assert e.value.code == "INVALID_ARGUMENT"


def test_every_armplanner_method_needs_the_token(token_server):
    from armplan import ArmPlannerClient, ArmplanError
    with ArmPlannerClient(token_server.address, timeout_s=5.0) as c:
        calls = [c.model, lambda: c.fk([0, 0.5, 0.5, 0]), lambda: c.ik_batch([]),
                 lambda: c.ik_packed([(0.25, 0, 0.05)]), lambda: c.detect(method="fit"),
                 lambda: c.check_state([0, 0.5, 0.5, 0]),
                 lambda: c.plan([0, 0.5, 0.5, 0], joints_rad=[0.1, 0.5, 0.5, 0]),
                 lambda: c.grip_run("close"), lambda: c.suggest_grip_threshold([50], [900])]
        for call in calls:
            with pytest.raises(ArmplanError) as e:
                call()
            assert e.value.code == "UNAUTHENTICATED"


def test_health_and_stop_stay_open(token_server):
    """Health answers without a token; Stop (not served by this build's handlers, or served)
    must never be refused for want of one."""
    from armplan import ArmPlannerClient
    with ArmPlannerClient(token_server.address, timeout_s=5.0) as c:
        assert c.health() == "SERVING"
    with grpc.insecure_channel(token_server.address) as ch:
        stop = ch.unary_unary("/armplan.v1.ArmPlanner/Stop")
        try:
            stop(b"", timeout=5.0)
            code = grpc.StatusCode.OK
        except grpc.RpcError as e:
            code = e.code()
        assert code != grpc.StatusCode.UNAUTHENTICATED


def test_armctl_token_file(token_server):
    run = lambda *a: subprocess.run([*ARMCTL, "--server", token_server.address,
                                     *a], capture_output=True, text=True, timeout=30)
    r = run("ik", "0.25", "0", "0.05")
    assert r.returncode == 1 and "UNAUTHENTICATED" in r.stderr
    r = run("--token-file", token_server.token_file, "ik", "0.25", "0", "0.05")
    assert r.returncode == 0, r.stderr
    assert TOKEN not in r.stdout + r.stderr


def test_token_from_environment_and_never_logged(tmp_path):
    env = dict(os.environ, ARMPLAN_AUTH_TOKEN=TOKEN)
    s = Server(env=env)
    try:
        assert code_of(s.address) == "UNAUTHENTICATED"
        assert code_of(s.address, token=OTHER_TOKEN) == "UNAUTHENTICATED"
        assert code_of(s.address, token=TOKEN) == "OK"
    finally:
        code, stderr = s.stop()
        stdout = s.proc.stdout.read()
    assert code == 0
    assert "bearer token required" in stderr
    assert TOKEN not in stderr and TOKEN not in stdout
    assert OTHER_TOKEN not in stderr and OTHER_TOKEN not in stdout


def test_token_file_and_environment_together_are_refused(tmp_path):
    env = dict(os.environ, ARMPLAN_AUTH_TOKEN=TOKEN)
    r = subprocess.run([SERVER_BIN, "--config", CONFIG, "--listen", "127.0.0.1:0",
                        "--auth-token-file", write_token(tmp_path / "t", TOKEN)],
                       capture_output=True, text=True, timeout=20, env=env)
    assert r.returncode == 2 and "got both" in r.stderr


def test_short_or_bad_token_is_refused_without_echo(tmp_path):
    for bad in ["Zq7xW", "Zq7xW has spaces within"]:
        r = subprocess.run([SERVER_BIN, "--config", CONFIG, "--listen", "127.0.0.1:0",
                            "--auth-token-file", write_token(tmp_path / "t", bad)],
                           capture_output=True, text=True, timeout=20)
        assert r.returncode != 0 and "expected" in r.stderr
        assert bad not in r.stderr


def test_rotated_token_expires_the_old_clients(tmp_path):
    """The 'expired connection': the server restarts with a new token on the same port; a client
    whose channel still carries the old one reconnects and is refused, the new one is served."""
    from armplan import ArmPlannerClient, ArmplanError
    first = Server("--auth-token-file", write_token(tmp_path / "a", TOKEN))
    port = first.address.rsplit(":", 1)[1]
    old = ArmPlannerClient(first.address, timeout_s=5.0, token=TOKEN)
    try:
        assert len(old.ik(0.25, 0.0, 0.05).solutions) >= 1
        first.stop()
        second = Server("--listen", f"127.0.0.1:{port}",
                        "--auth-token-file", write_token(tmp_path / "b", OTHER_TOKEN))
        try:
            with pytest.raises(ArmplanError) as e:
                # The channel reconnects on its own; the first call may see the old connection
                # go away, so allow one UNAVAILABLE before the verdict.
                try:
                    old.ik(0.25, 0.0, 0.05)
                except ArmplanError as first_error:
                    if first_error.code != "UNAVAILABLE":
                        raise
                    old.ik(0.25, 0.0, 0.05)
            assert e.value.code == "UNAUTHENTICATED"
            assert code_of(second.address, token=OTHER_TOKEN) == "OK"
        finally:
            second.stop()
    finally:
        old.close()
        first.stop()


# --- TLS ------------------------------------------------------------------------------------

def openssl(*args, cwd):
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True, timeout=60)


def make_ca(d, name):
    openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2", "-subj", f"/CN={name}",
            "-keyout", f"{name}.key", "-out", f"{name}.pem", cwd=d)
    return d / f"{name}.pem"


def make_cert(d, name, ca, san=None):
    """A key and a certificate for `name` signed by CA `ca` (files <name>.key, <name>.pem)."""
    openssl("req", "-newkey", "rsa:2048", "-nodes", "-subj", f"/CN={name}",
            "-keyout", f"{name}.key", "-out", f"{name}.csr", cwd=d)
    ext = d / f"{name}.ext"
    ext.write_text(f"subjectAltName={san}\n" if san else "extendedKeyUsage=clientAuth\n")
    openssl("x509", "-req", "-in", f"{name}.csr", "-CA", f"{ca}.pem", "-CAkey", f"{ca}.key",
            "-CAcreateserial", "-days", "2", "-extfile", ext.name, "-out", f"{name}.pem", cwd=d)
    return str(d / f"{name}.pem"), str(d / f"{name}.key")


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    d = tmp_path_factory.mktemp("pki")
    ca = str(make_ca(d, "ca"))
    other_ca = str(make_ca(d, "otherca"))
    server_cert, server_key = make_cert(d, "server", "ca", san="DNS:localhost,IP:127.0.0.1")
    client_cert, client_key = make_cert(d, "client", "ca")
    rogue_cert, rogue_key = make_cert(d, "rogue", "otherca")
    return dict(ca=ca, other_ca=other_ca, server_cert=server_cert, server_key=server_key,
                client_cert=client_cert, client_key=client_key, rogue_cert=rogue_cert,
                rogue_key=rogue_key)


def test_tls_server_certificate(pki):
    tls = dict(tls_ca=pki["ca"])
    s = Server("--tls-cert", pki["server_cert"], "--tls-key", pki["server_key"],
               client_options=tls)
    try:
        assert code_of(s.address, **tls) == "OK"
        # A plaintext client cannot talk to it; a client that trusts another CA refuses it.
        assert code_of(s.address) == "UNAVAILABLE"
        assert code_of(s.address, tls_ca=pki["other_ca"]) == "UNAVAILABLE"
    finally:
        s.stop()


def test_mutual_tls_refuses_clients_without_a_signed_certificate(pki):
    mine = dict(tls_ca=pki["ca"], tls_cert=pki["client_cert"], tls_key=pki["client_key"])
    s = Server("--tls-cert", pki["server_cert"], "--tls-key", pki["server_key"],
               "--tls-client-ca", pki["ca"], client_options=mine)
    try:
        assert code_of(s.address, **mine) == "OK"
        assert code_of(s.address, tls_ca=pki["ca"]) == "UNAVAILABLE"
        assert code_of(s.address, tls_ca=pki["ca"], tls_cert=pki["rogue_cert"],
                       tls_key=pki["rogue_key"]) == "UNAVAILABLE"
    finally:
        _, stderr = s.stop()
    assert "mutual TLS" in stderr


def test_tls_and_token_together(pki, tmp_path):
    tls = dict(tls_ca=pki["ca"])
    s = Server("--tls-cert", pki["server_cert"], "--tls-key", pki["server_key"],
               "--auth-token-file", write_token(tmp_path / "t", TOKEN), client_options=tls)
    try:
        assert code_of(s.address, **tls) == "UNAUTHENTICATED"
        assert code_of(s.address, token=TOKEN, **tls) == "OK"
        r = subprocess.run([*ARMCTL, "--server", s.address, "--tls-ca",
                            pki["ca"], "--token-file", str(tmp_path / "t"), "ik", "0.25", "0",
                            "0.05"], capture_output=True, text=True, timeout=30)
        assert r.returncode == 0, r.stderr
    finally:
        s.stop()


def test_tls_needs_cert_and_key(pki):
    r = subprocess.run([SERVER_BIN, "--config", CONFIG, "--listen", "127.0.0.1:0",
                        "--tls-cert", pki["server_cert"]], capture_output=True, text=True,
                       timeout=20)
    assert r.returncode != 0 and "expected both a certificate and a key" in r.stderr
