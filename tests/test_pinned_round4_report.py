"""Pinned output of motionkit.report (issue 25): every `motionkit eval` prints through it.

The expected texts are written out character by character (column widths worked out by hand),
and the JSON / CSV values are the plain Python values a reader of the file gets back.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.report import format_csv, format_json, format_table, render


def test_table_aligns_names_left_and_values_right_with_four_decimals():
    result = {"summary": {"fid_k": 31.25, "bas": float("nan"), "n": 3},
              "info": {"protocol": "bailando", "sigma": 3.0}}
    assert format_table(result) == "\n".join([
        "metric    value",
        "------  -------",
        "fid_k   31.2500",
        "bas         nan",
        "n             3",
        "",
        "protocol: bailando",
        "sigma: 3.0000",
    ])
    assert render(result) == format_table(result)


def test_table_widths_follow_the_longest_name_and_value():
    result = {"summary": {"r_precision_top3": 0.123456, "x": 12345.5}}
    assert format_table(result).splitlines() == [
        "metric                 value",
        "----------------  ----------",
        "r_precision_top3      0.1235",
        "x                 12345.5000",
    ]
    assert format_table({}) == "metric  value\n------  -----"
    assert format_table({"summary": {}, "info": {}}) == "metric  value\n------  -----"


def test_json_holds_plain_values_in_order():
    result = {"summary": {"b": np.float32(0.5), "a": float("inf"), "c": np.int64(7), "d": np.float64("-inf"),
                          "e": np.array(np.nan)},
              "per_sequence": [{"id": "x", "v": np.array([1, 2]), "w": (np.float64(-0.25), float("nan"))}],
              "info": {1: {"nested": np.array(2.5)}, "flag": True, "none": None}}
    text = render(result, "json")
    # Non-finite numpy scalars and 0-d arrays become null too (strict JSON has no Infinity / NaN).
    assert text.startswith('{\n  "summary": {\n    "b": 0.5,\n    "a": null,\n    "c": 7,\n    "d": null,\n'
                           '    "e": null\n  },')
    assert json.loads(text) == {
        "summary": {"b": 0.5, "a": None, "c": 7, "d": None, "e": None},
        "per_sequence": [{"id": "x", "v": [1, 2], "w": [-0.25, None]}],
        "info": {"1": {"nested": 2.5}, "flag": True, "none": None},
    }
    assert list(json.loads(text)["summary"]) == ["b", "a", "c", "d", "e"]
    assert format_json(result) == text


def test_csv_rows_of_the_summary_without_a_trailing_newline():
    result = {"summary": {"fid_k": 31.25, "bas": np.float64(0.2), "pfc": float("-inf"), "n": np.int32(4),
                          "note": "a,b"},
              "info": {"ignored": 1}}
    assert render(result, "csv") == 'metric,value\nfid_k,31.25\nbas,0.2\npfc,\nn,4\nnote,"a,b"'
    assert format_csv({}) == "metric,value"
    # Only the csv writer's own line end is taken off the last row, nothing of its value.
    assert format_csv({"summary": {"label": "MAX", "note": "padded  "}}) == "metric,value\nlabel,MAX\nnote,padded  "
    assert format_csv({"summary": {"note": "padded  ", "label": "MAX"}}) == "metric,value\nnote,padded  \nlabel,MAX"


@pytest.mark.parametrize("fmt", ["xml", "TABLE", None, 1])
def test_unknown_format_is_refused(fmt):
    with pytest.raises(ParameterError, match=r"^format must be one of \('table', 'json', 'csv'\), got "):
        render({"summary": {}}, fmt)
