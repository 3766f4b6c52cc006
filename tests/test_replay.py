"""The replay operator: one parse per recording, and its block path the same bits as its ticks."""

from __future__ import annotations

import numpy as np
import pytest

from telescale.operator.base import Operator
from telescale.operator.replay import ReplayOperator, load_master_csv

CSV = """t,arm,x,y,z,jaw,qw,qx,qy,qz,clutch
0.1,left,0.0,0.0,0.0,0.6,1,0,0,0,0
0.35,left,0.013,-0.002,0.004,0.2,1,0,0,0,1
0.35,left,0.014,-0.002,0.004,0.1,1,0,0,0,0
0.9,left,-0.02,0.01,-0.003,-0.3,0.7071067811865476,0.7071067811865476,0,0,0
0.2,right,0.001,0.002,0.003,0.6,0,0,0,1,0
1.3,right,0.03,0.0,-0.01,0.4,0,0,0,1,0
"""
NO_QUAT = """t,arm,x,y,z,jaw
0.0,left,0.0,0.0,0.0,0.6
0.5,left,0.01,0.0,0.0,0.3
0.25,right,0.0,0.01,0.0,0.6
1.3,right,0.0,0.02,0.0,0.6
"""


@pytest.mark.parametrize("text", [CSV, NO_QUAT], ids=["quaternions", "the tool's orientation"])
def test_the_block_path_is_the_tick_path_bit_for_bit(tmp_path, text):
    path = tmp_path / "m.csv"
    path.write_text(text)
    quats = {"left": np.array([0.0, 1.0, 0.0, 0.0]), "right": np.array([0.0, 0.0, 1.0, 0.0])}
    ts = np.arange(0, 1600) * 0.001  # before the first rows, between, on a repeated time, after
    fast = ReplayOperator(path, quats)
    slow = ReplayOperator(path, quats)
    n_fast, a = fast.act_block(ts, None)
    n_slow, b = Operator.act_block(slow, ts, [(0, None)])
    assert n_fast == n_slow == 1302  # stops after the first tick past the last row (1.3 s)
    for arm in ("left", "right"):
        for field in ("position", "quat", "jaw", "clutch"):
            x, y = getattr(a[arm], field), getattr(b[arm], field)
            assert x.dtype == y.dtype and np.array_equal(x, y), (arm, field)
    assert fast.done() and slow.done() and fast.phase == slow.phase


def test_a_recording_is_parsed_once_while_it_stays_the_same(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text(CSV)
    first = load_master_csv(path)
    assert load_master_csv(str(path)) is first  # the check and the operator share one parse
    assert not first["left"]["pos"].flags.writeable
    path.write_text(CSV.replace("0.013", "0.015"))
    again = load_master_csv(path)
    assert again is not first and again["left"]["pos"][1, 0] == 0.015


@pytest.mark.parametrize(
    "text",
    [
        CSV,
        NO_QUAT,
        CSV.replace("\n0.2,", "\n\n0.2,"),  # a blank line
        CSV.replace("\n", "\r\n"),  # Windows line ends
        CSV.replace(",0\n", ",\n"),  # empty clutch fields (the csv module's path)
        CSV.replace("left", '"left"'),  # quoted fields (the csv module's path)
        CSV.replace("clutch", "clutch,note").replace(",0\n", ",0,hi\n").replace(",1\n", ",1,x\n"),
        NO_QUAT.replace("t,arm,", "arm,t,").replace(",left,", ",").replace(",right,", ","),
    ],
    ids=["quaternions", "no quaternions", "blank line", "crlf", "empty clutch", "quoted",
         "extra column", "columns reordered"],
)  # fmt: skip
def test_the_column_parser_gives_the_row_parsers_values(tmp_path, text):
    from telescale.operator.replay import _parse_columns, _parse_rows

    if text.startswith("arm,t,"):  # put the arm names back in front
        lines = text.splitlines()
        arms = ["left", "left", "right", "right"]
        text = "\n".join([lines[0]] + [f"{a},{r}" for a, r in zip(arms, lines[1:], strict=True)])

    path = tmp_path / "m.csv"
    path.write_text(text)
    fast, slow = _parse_columns(text), _parse_rows(path, text)
    assert fast is not None and fast.keys() == slow.keys()
    for arm in slow:
        for k in slow[arm]:
            a, b = fast[arm][k], slow[arm][k]
            assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True), (arm, k)


@pytest.mark.parametrize(
    "bad",
    ["0.1,left,x,0,0,0.6", "0.1,left,0,0,0", "0.1,middle,0,0,0,0.6", "0.1,left,0,0,0,9",
     "-1,left,0,0,0,0.6"],
)  # fmt: skip
def test_what_the_column_parser_does_not_take_the_row_parser_names(tmp_path, bad):
    from telescale.errors import ConfigError
    from telescale.operator.replay import _parse_columns

    text = "t,arm,x,y,z,jaw\n0.0,left,0,0,0,0.6\n" + bad + "\n"
    assert _parse_columns(text) is None
    path = tmp_path / "m.csv"
    path.write_text(text)
    with pytest.raises(ConfigError, match="line 3"):
        load_master_csv(path)
