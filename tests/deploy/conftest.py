"""The service's real server on 127.0.0.1, shared by the service tests of a module."""

import socket
import threading
import time
from contextlib import contextmanager

import pytest
import uvicorn

from gripforce.data import Dataset
from gripforce.deploy.predictor import Predictor
from gripforce.deploy.service import create_app, server_config

TOKEN = "s3cret"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@contextmanager
def serving(predictor: Predictor):
    """``predictor``'s app on a free port of 127.0.0.1, in a thread, until the block ends."""
    with serving_app(create_app(predictor, token=TOKEN, max_body_bytes=200_000, body_timeout_s=2.0)) as url:
        yield url


@contextmanager
def serving_app(app):
    """``app`` on a free port of 127.0.0.1, in a thread, until the block ends."""
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    sock.close()
    srv = uvicorn.Server(server_config(app, "127.0.0.1", port, header_timeout_s=2.0, log_level="warning"))
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not srv.started and time.monotonic() < deadline:
        time.sleep(0.05)
    assert srv.started
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        srv.should_exit = True
        thread.join(timeout=10)


@pytest.fixture(scope="module")
def server(tiny_run, learn_data):
    predictor = Predictor.load(tiny_run, "torch")
    with Dataset.open(learn_data) as ds:
        pairs = [ds.images(r.id) for r in ds.trials()[:10]]
    with serving(predictor) as url:
        yield url, predictor, pairs
