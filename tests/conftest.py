"""Shared fixtures: the shipped codec, and a running embedded hub on a free port."""

from __future__ import annotations

import logging
from collections.abc import Iterator

import pytest

from dbc import Codec
from transport.hub import Hub

logging.getLogger("can.interfaces.socketcand").setLevel(logging.ERROR)


@pytest.fixture(scope="session")
def codec() -> Codec:
    return Codec.default()


@pytest.fixture
def hub() -> Iterator[Hub]:
    with Hub(port=0) as running:
        yield running


@pytest.fixture
def hub_config(hub: Hub) -> dict:
    return {"interface": "socketcand", "channel": "hil0", "host": "127.0.0.1", "port": hub.port}
