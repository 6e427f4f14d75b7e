"""Who may send data: the shared secret and what a connection may do before it gave it.

Why a list of pre-authentication commands: Unity's connector sends registrations and
``__topic_list`` on its own right after connecting (``RefreshTopicsList`` in
``OnConnectionStartedCallback``), before the app can publish the secret. Refusing those would
close every stock-connector connection of a bridge with a secret; the topic list reveals only
the public table.
"""

from __future__ import annotations

import hmac
from typing import Final

from vr_bridge import protocol as p

PRE_AUTH_COMMANDS: Final = frozenset(
    (
        p.AUTH,
        p.TOPIC_LIST,
        p.LOG,
        p.WARN,
        p.ERROR,
        p.PUBLISH,
        p.SUBSCRIBE,
        p.ROS_SERVICE,
        p.UNITY_SERVICE,
        p.REMOVE_PUBLISHER,
        p.REMOVE_SUBSCRIBER,
        p.REMOVE_ROS_SERVICE,
        p.REMOVE_UNITY_SERVICE,
        p.HANDSHAKE,
    )
)


def allowed_before_auth(command: str) -> bool:
    return command in PRE_AUTH_COMMANDS


def secret_matches(given: str, expected: str) -> bool:
    """Constant-time comparison (a timing side channel must not reveal the secret)."""
    return hmac.compare_digest(given.encode("utf-8"), expected.encode("utf-8"))
