"""Who may send before authenticating, and the secret comparison (the bridge's own tests check
that a connection without the secret is refused and closed; these pin the rules it uses)."""

from __future__ import annotations

import pytest

from vr_bridge import protocol as p
from vr_bridge.auth import PRE_AUTH_COMMANDS, allowed_before_auth, secret_matches
from vr_bridge.interface_table import DECISION_TOPICS


@pytest.mark.parametrize("command", sorted(PRE_AUTH_COMMANDS))
def test_the_stock_connectors_commands_are_allowed_before_auth(command: str) -> None:
    assert allowed_before_auth(command)


@pytest.mark.parametrize(
    "command", [p.REQUEST, p.RESPONSE, "__auth ", "__AUTH", "", *sorted(DECISION_TOPICS.values())]
)
def test_data_and_requests_need_the_secret_first(command: str) -> None:
    assert not allowed_before_auth(command)


@pytest.mark.parametrize(
    ("given", "expected", "matches"),
    [
        ("s3cret", "s3cret", True),
        ("", "", True),
        ("héadset-ü", "héadset-ü", True),
        ("s3cret", "s3creT", False),
        ("s3cre", "s3cret", False),
        ("s3cret!", "s3cret", False),
        ("", "s3cret", False),
        ("héadset", "headset", False),
    ],
)
def test_the_secret_matches_only_when_equal(given: str, expected: str, matches: bool) -> None:
    assert secret_matches(given, expected) is matches
