"""The test command blocks the network except 127.0.0.1 (tools/test.sh passes --disable-socket);
Unix-domain sockets, local IPC, stay open (--allow-unix-socket)."""

from __future__ import annotations

import socket

import pytest


@pytest.mark.filterwarnings("ignore:A test tried to use socket")
def test_only_loopback_is_reachable(request):
    if not request.config.getoption("disable_socket", default=False):
        pytest.skip("run without --disable-socket (tools/test.sh always passes it)")
    from pytest_socket import SocketBlockedError, SocketConnectBlockedError

    with pytest.raises((SocketBlockedError, SocketConnectBlockedError)):
        # TEST-NET-1 (RFC 5737): never routed; the block must fire before any packet is sent.
        socket.create_connection(("192.0.2.1", 80), timeout=1)
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    client = socket.create_connection(server.getsockname(), timeout=5)
    client.close()
    server.close()


def test_unix_domain_sockets_stay_open_for_local_ipc(request, tmp_path):
    if not request.config.getoption("disable_socket", default=False):
        pytest.skip("run without --disable-socket (tools/test.sh always passes it)")
    if not hasattr(socket, "AF_UNIX"):
        pytest.skip("no Unix-domain sockets here")
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(str(tmp_path / "ipc"))
    server.listen(1)
    client = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    client.connect(str(tmp_path / "ipc"))  # what pytest-socket checks, and lets through
    client.close()
    server.close()
