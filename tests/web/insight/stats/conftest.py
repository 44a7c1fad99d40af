"""Fixtures of the statistics tests; the data builders live in ``world.py``."""

import pytest
from django.contrib.auth.models import User

from .world import World, make_user


@pytest.fixture
def world(db) -> World:
    return World()


@pytest.fixture
def manager(db) -> User:
    return make_user("boss", "manager")


@pytest.fixture
def manager_client(client, manager):
    client.force_login(manager)
    return client
