"""The checker of quoted numbers (tests/quoting.py) fails on a number wrong beyond its
stated precision, and passes the last-digit moves that another processor makes."""

from __future__ import annotations

import pytest
from helpers import REPO
from quoting import Quote, close, present, same_output, unit


def test_one_unit_of_the_last_quoted_digit():
    assert unit("1.03") == pytest.approx(0.01)
    assert unit("4.62e-05") == pytest.approx(1e-7)
    assert unit("902") == 1.0
    assert close("0.193", 0.19349)  # the page's own rounding
    assert close("0.193", 0.1939)  # and a last-digit move of another machine
    assert not close("0.193", 0.1942)  # beyond one unit: wrong
    assert close("902", 902.4, count=False)
    assert not close("10", 11, count=True)  # counts are equal or wrong
    assert close("1.05", 1.09, rel=0.05)
    assert not close("1.05", 1.11, rel=0.05)


def test_a_quote_is_found_with_its_numbers_to_their_precision():
    page = "it chatters (torque variation 9.0e5 N m) and leaves the band (1.04 mm after 0.5 s)"
    present(page, [Quote("({:.2f} mm after 0.5 s)", 1.0449)], "page")
    with pytest.raises(AssertionError, match=r"does not say what the run measured"):
        present(page, [Quote("({:.2f} mm after 0.5 s)", 1.06)], "page")
    present(page, [Quote("variation {:.1e} N m", 9.3e5, rel=0.05)], "page")
    with pytest.raises(AssertionError):
        present(page, [Quote("variation {:.1e} N m", 9.3e5)], "page")  # 0.1e5 is one unit
    with pytest.raises(AssertionError):
        present(page, [Quote("in {} of them", 4)], "page")  # not on the page at all


def test_printed_output_is_the_same_words_and_numbers_to_their_digits():
    shown = "designed gains: Kd 0.0453..187 N m s/rad, poles -240, -250 1/s\nband error 4.62e-05 mm"
    same_output(shown, shown.replace("0.0453", "0.0454"), "block")
    with pytest.raises(AssertionError, match="beyond their precision"):
        same_output(shown, shown.replace("0.0453", "0.0465"), "block")
    with pytest.raises(AssertionError, match="prints what its page does not show"):
        same_output(shown, shown.replace("poles", "zeros"), "block")
    with pytest.raises(AssertionError, match="beyond their precision"):
        same_output(shown, shown.replace("-250", "-251"), "block")  # integers are exact


def test_a_wrong_number_on_a_page_fails_its_test(tmp_path):
    """A real page and the real check: the own-arm page's gains, one digit off."""
    page = (REPO / "docs" / "own_arm.md").read_text()
    shown = page.split("```text\n", 1)[1].split("```", 1)[0]
    same_output(shown, shown, "docs/own_arm.md")
    wrong = shown.replace("Kd 0.0453", "Kd 0.0473")
    assert wrong != shown
    with pytest.raises(AssertionError, match=r"0\.0453 \(printed 0\.0473\)"):
        same_output(shown, wrong, "docs/own_arm.md")
