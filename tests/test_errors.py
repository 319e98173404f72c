"""Error messages stay bounded, whatever value they hold."""

from __future__ import annotations

import pickle

import pytest

import finemotion as fm
from finemotion.errors import MESSAGE_LIMIT


def test_a_2_million_entry_q_guess_gives_a_short_message_and_keeps_the_value():
    guess = ["x"] * 2_000_000  # repr: 10 MB
    with pytest.raises(fm.InvalidArrayError) as caught:
        fm.paper_arm().as_configuration(guess, "q_guess")
    message = str(caught.value)
    assert message.startswith("q_guess must be an array of 2 numbers, got ['x', 'x',")
    assert message.endswith(", ...]")
    assert len(message) < 200
    assert caught.value.value is guess  # the whole value stays on the exception


def test_every_finemotion_error_message_is_cut_to_the_limit_with_a_marker():
    huge = "a" * 3000 + "b" * 10_000_000 + "the remedy"
    error = fm.ConfigError(huge, name="q_guess", value=None)
    message = str(error)
    assert len(message) <= MESSAGE_LIMIT
    assert message.startswith("a" * 3000)
    assert message.endswith("the remedy")
    cut = len(huge) - 3000 - 800
    assert f"[{cut:,} characters left out]" in message
    assert error.args == (message,)  # what crosses processes is the short message too
    assert len(pickle.dumps(error.args)) < 2 * MESSAGE_LIMIT
    # Bases that format their own message (ImportError, FileNotFoundError) are bounded too.
    for other in (
        fm.MissingDependencyError("m" * 100_000, install="pip install x"),
        fm.URDFNotFoundError("u" * 100_000),
    ):
        assert len(str(other)) <= MESSAGE_LIMIT
    assert str(fm.ConfigError("short", name="x")) == "short"
