"""Strict JSON numbers (issue 22, section 4): a literal beyond the double range, NaN, a string or a boolean
where a number belongs is refused by name, with where it stands."""

from __future__ import annotations

import pytest

from lmict.symbolic.base.jsonnum import number_array, strict_loads
from lmict.symbolic.errors import DesignFileError, InfeasibleReferenceError
from lmict.symbolic.files.designfile import parse_design_text

BIG = "1" + "0" * 400            # 401 digits: float() of it raises OverflowError
JUST_OVER = "2" + "0" * 308      # 309 digits, 2e308 > the largest double


@pytest.mark.parametrize("literal", [BIG, "-" + BIG, JUST_OVER, "1e400", "-1.5e309", "9" * 5000])
def test_a_number_beyond_the_double_range_is_refused_with_its_line(literal):
    with pytest.raises(InfeasibleReferenceError, match=r"r\.json: the number .* at line 2 column 7 .*overflows"):
        strict_loads('{"a": 1,\n "t": ' + literal + "}", "r.json", InfeasibleReferenceError)


def test_numbers_in_range_keep_their_type():
    d = strict_loads('{"n": 4, "x": 1.5e308, "y": ' + "1" + "0" * 300 + ', "s": "1e400"}', "f", ValueError)
    assert d["n"] == 4 and isinstance(d["n"], int) and d["x"] == 1.5e308 and d["y"] == 10**300
    assert d["s"] == "1e400"      # a string is not a number literal


def test_nan_is_refused_by_name():
    with pytest.raises(DesignFileError, match="non-finite number NaN at line 1 column 7"):
        strict_loads('{"X": NaN}', "d.json", DesignFileError)


def test_a_design_text_with_a_huge_integer_is_a_design_file_error():
    with pytest.raises(DesignFileError, match="d.json: the number 1000000000...000000 .*401 digits"):
        parse_design_text('{"alpha": ' + BIG + "}", "d.json")


@pytest.mark.parametrize(("value", "shown"), [('"0.2"', '"0.2" (str)'), ("true", "true (bool)"),
                                              ("null", "null (NoneType)"), ("{}", "{} (dict)")])
def test_number_array_refuses_what_is_not_a_number(value, shown):
    import json

    v = json.loads("[[0, 1.5], [2, " + value + "]]")
    pattern = r"q\[1\]\[1\] is " + shown.replace("(", r"\(").replace(")", r"\)")
    with pytest.raises(InfeasibleReferenceError, match=pattern):
        number_array(v, "q", InfeasibleReferenceError)
    assert number_array([[0, 1.5], [2, 3]], "q", ValueError).tolist() == [[0.0, 1.5], [2.0, 3.0]]
