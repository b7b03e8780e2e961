"""The schema helper every configuration file uses: one line naming the file, the key path and
what was expected; defaults filled in; the input never modified."""

from __future__ import annotations

import copy
import re

import numpy as np
import pytest

from corhda_kinematics.schema import (
    AnyOf,
    Array,
    Bool,
    Choice,
    Instance,
    Int,
    ListOf,
    Map,
    Num,
    SchemaError,
    Str,
    Value,
    Where,
    check,
    check_assumptions,
    merge_overrides,
    read_yaml,
)


class FileError(ValueError):
    """A caller's own error type."""


SPEC = Map({
    "schema_version": Choice((1,)),
    "name": Str(nonempty=True),
    "n": Int(1, 16, dim="n"),
    "table": Array(("n", 3)),
    "gain": Num(0.0, 10.0, lo_open=True),
    "mode": Choice(("a", "b"), default="a"),
    "section": Map({
        "rate_hz": Num(1.0, 1e4, default=100.0),
        "on": Bool(default=True),
        "inner": Map({"depth_m": Num(0.0, 1.0)}, default={"depth_m": 0.5}),
    }, default={}),
    "boxes": ListOf(Map({"min": Array((3,)), "max": Array((3,))})),
    "free": Map(other=Num(), default={}),
})


def _good() -> dict:
    return {"schema_version": 1, "name": "x", "n": 2, "table": [[0, 0, 0], [1, 1, 1]], "gain": 2,
            "section": {"inner": {"depth_m": 0.25}}, "boxes": [{"min": [0, 0, 0], "max": [1, 1, 1]}],
            "free": {"anything": 3}}


def _refused(value: dict, error: type[ValueError] = FileError, source: str = "robot.yaml") -> str:
    """The message of refusing ``value``; the value is left unchanged and the message is one line."""
    before = copy.deepcopy(value)
    with pytest.raises(error) as exc:
        check(SPEC, value, error, source)
    assert value == before
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


def _edit(path: str, new: object = None, delete: bool = False) -> dict:
    d = _good()
    node = d
    keys = path.split(".")
    for k in keys[:-1]:
        node = node[int(k)] if isinstance(node, list) else node[k]
    if delete:
        del node[keys[-1]]
    else:
        node[keys[-1]] = new
    return d


def test_a_good_value_is_converted_with_defaults():
    v = check(SPEC, _good(), FileError, "robot.yaml")
    assert v["gain"] == 2.0 and isinstance(v["gain"], float)
    assert v["mode"] == "a"                                                   # absent: the default
    assert v["section"] == {"rate_hz": 100.0, "on": True, "inner": {"depth_m": 0.25}}
    assert v["table"].shape == (2, 3) and not v["table"].flags.writeable
    assert v["boxes"][0]["max"].tolist() == [1.0, 1.0, 1.0]
    assert v["free"] == {"anything": 3.0}
    null = check(SPEC, {**_good(), "section": None, "boxes": None}, FileError)  # optional map, list: empty
    assert null["section"]["inner"] == {"depth_m": 0.5} and null["boxes"] == []


def test_an_unknown_key_is_named_with_what_is_allowed():
    assert _refused({**_good(), "gian": 2}) == (
        "robot.yaml: gian: unknown key; allowed here: schema_version, name, n, table, gain, mode, section, boxes, free")
    msg = _refused(_edit("section.inner.depht_m", 0.1))
    assert msg == "robot.yaml: section.inner.depht_m: unknown key; allowed here: depth_m"


def test_a_wrong_type_names_the_key_path_and_what_was_expected():
    assert _refused(_edit("gain", "lots")) == "robot.yaml: gain: expected a number in (0, 10], got 'lots'"
    assert _refused(_edit("gain", True)) == "robot.yaml: gain: expected a number in (0, 10], got True"
    assert _refused(_edit("section.on", "yes")) == "robot.yaml: section.on: expected true or false, got 'yes'"
    assert _refused(_edit("n", 2.5)) == "robot.yaml: n: expected an integer in [1, 16], got 2.5"
    assert _refused(_edit("mode", "c")) == "robot.yaml: mode: expected 'a' or 'b', got 'c'"
    assert _refused(_edit("section", 5)) == "robot.yaml: section: expected a mapping, got 5"
    assert _refused(_edit("boxes", 5)) == "robot.yaml: boxes: expected a list, got 5"
    assert _refused(_edit("gain", float("nan"))) == "robot.yaml: gain: expected a number in (0, 10], got nan"
    assert _refused([1, 2]) == "robot.yaml: top level: expected a mapping, got [1, 2]"


def test_a_value_out_of_range_names_the_bound():
    assert _refused(_edit("gain", 0)) == "robot.yaml: gain: 0 below the allowed range (> 0)"
    assert _refused(_edit("gain", 11.5)) == "robot.yaml: gain: 11.5 above the allowed range (<= 10)"
    assert _refused(_edit("section.rate_hz", 0.5)) == "robot.yaml: section.rate_hz: 0.5 below the allowed range (>= 1)"
    assert _refused(_edit("n", 17)) == "robot.yaml: n: 17 above the allowed range (<= 16)"


def test_a_missing_required_key_says_what_was_expected():
    assert _refused(_edit("gain", delete=True)) == "robot.yaml: gain: missing; expected a number in (0, 10]"
    assert _refused(_edit("section.inner.depth_m", delete=True)) == (
        "robot.yaml: section.inner.depth_m: missing; expected a number in [0, 1]")


def test_nested_paths_name_list_items_and_shapes_from_a_sibling():
    assert _refused(_edit("boxes.0.min", [0, 0])) == "robot.yaml: boxes[0].min: shape (2,), expected (3,)"
    # the table's rows are the n given before it
    assert _refused(_edit("table", [[0, 0, 0]] * 3)) == "robot.yaml: table: shape (3, 3), expected (2, 3)"
    assert _refused(_edit("table", [[0, 0, "x"]] * 2)).startswith(
        "robot.yaml: table: expected an array of shape (2, 3), not a numeric array (")
    assert _refused(_edit("table", [[0, 0, np.inf]] * 2)) == "robot.yaml: table: contains non-finite values"


def test_without_a_file_the_message_starts_with_the_key_path():
    with pytest.raises(SchemaError, match=r"^section\.rate_hz: expected a number in \[1, 10000\], got None$"):
        check(SPEC, _edit("section.rate_hz", None))


def test_the_input_is_never_modified():
    table = np.zeros((2, 3))
    good = {**_good(), "table": table}
    v = check(SPEC, good)
    assert table.flags.writeable and v["table"] is not table                 # a read-only copy
    v["section"]["inner"]["depth_m"] = 9.0                                   # the defaults are copies too
    assert check(SPEC, _good())["section"]["rate_hz"] == 100.0
    assert SPEC.fields["section"].fields["inner"].default == {"depth_m": 0.5}


def test_options_of_the_specs():
    at = Where(FileError, "f.yaml", "k")
    assert Num().check("1.0e5", at) == 1e5                                   # PyYAML's string for 1.0e5
    with pytest.raises(FileError, match="^f.yaml: k: expected a finite number, got '1.0'$"):
        Num(strings=False, noun="a finite number").check("1.0", at)
    assert Num(0.0, 1.0, words=("derived",)).check("derived", at) == "derived"
    assert Int(0, integral=True).check(25.0, at) == 25
    with pytest.raises(FileError, match=r"^f.yaml: k: expected an integer >= 0, got 25.5$"):
        Int(0, integral=True).check(25.5, at)
    assert Array((2,), zeros=True).check("zeros", at).tolist() == [0.0, 0.0]
    with pytest.raises(FileError, match=r"values must lie in \[0, 0.5\]"):
        Array((2,), lo=0.0, hi=0.5).check([0.1, 0.6], at)
    exact = Map({"a": Num(), "b": Num()}, exact=True)
    with pytest.raises(FileError, match=r"^f.yaml: k: expected exactly \['a', 'b'\] \(missing b; unknown c\)$"):
        exact.check({"a": 1, "c": 2}, at)
    with pytest.raises(FileError, match="^f.yaml: k.x: not allowed; allowed here: a$"):
        Map({"a": Value()}, unknown="not allowed").check({"x": 1}, at)
    with pytest.raises(FileError, match="^f.yaml: k: expected a non-empty mapping, got {}$"):
        Map(other=Value(), nonempty=True).check({}, at)
    long = Where(FileError, "f.yaml", "k").message("line one\n   line two")
    assert long == "f.yaml: k: line one line two"
    assert len(re.sub(r".*got ", "", _refused(_edit("gain", list(range(500)))))) <= 80   # a long value is cut


def test_choice_instance_and_a_non_empty_list():
    at = Where(FileError, "f.yaml", "k")
    assert Choice((1, -1)).check(-1, at) == -1
    with pytest.raises(FileError, match=r"^f.yaml: k: expected 1 or -1, got True$"):   # a bool is not a number
        Choice((1, -1)).check(True, at)
    assert Choice((True, "auto")).check(True, at) is True
    assert Instance(str, int).check(3, at) == 3 and Instance(str, int).check("x", at) == "x"
    with pytest.raises(FileError, match=r"^f.yaml: k: expected a str or an int, got 2.5$"):
        Instance(str, int).check(2.5, at)
    with pytest.raises(FileError, match=r"^f.yaml: k: expected a scalar, got \[1\]$"):
        Instance(str, expected="a scalar").check([1], at)
    assert ListOf(Int(), nonempty=True).check([1], at) == [1]
    for empty in ([], None):
        with pytest.raises(FileError, match=r"^f.yaml: k: expected a non-empty list, got "):
            ListOf(Int(), nonempty=True).check(empty, at)


def test_any_of_takes_the_first_form_that_matches_and_names_the_inner_key_path():
    words = AnyOf(Str(), ListOf(Str()))
    at = Where(FileError, "f.yaml", "prefix")
    assert words.check("ip netns", at) == "ip netns" and words.check(["a", "b"], at) == ["a", "b"]
    with pytest.raises(FileError, match=r"^f.yaml: prefix: expected a string or a list, got 5$"):
        words.check(5, at)
    # a list whose item is wrong: the item's own message, not "expected a string or a list"
    with pytest.raises(FileError, match=r"^f.yaml: prefix\[1\]: expected a string, got 3$"):
        words.check(["a", 3], at)
    picks = AnyOf(ListOf(Map({"p": Num()})), Map({"picks": ListOf(Map({"p": Num()}))}))
    assert picks.check({"picks": [{"p": 1}]}, at) == {"picks": [{"p": 1.0}]}
    with pytest.raises(FileError, match=r"^f.yaml: prefix.pics: unknown key; allowed here: picks$"):
        picks.check({"pics": []}, at)
    with pytest.raises(FileError, match=r"^f.yaml: prefix\[0\].p: expected a number, got 'x'$"):
        picks.check([{"p": "x"}], at)
    nested = Map({"x": AnyOf(Int(), AnyOf(Str(), ListOf(Str())))})          # an AnyOf inside another
    with pytest.raises(FileError, match=r"^f.yaml: prefix.x\[0\]: expected a string, got 1.5$"):
        nested.check({"x": [1.5]}, at)
    assert nested.check({"x": 4}, at) == {"x": 4}


def test_merge_overrides_keeps_to_the_base_keys():
    base = {"cable": {"ea_n": 1.0, "d_s": 0.1}, "name": "r"}
    at = Where(FileError, "p.yaml", "overrides")
    merged = merge_overrides(base, {"cable": {"ea_n": 2.0}}, at, "the robot description")
    assert merged == {"cable": {"ea_n": 2.0, "d_s": 0.1}, "name": "r"} and base["cable"]["ea_n"] == 1.0
    with pytest.raises(FileError, match="^p.yaml: overrides.cable.ea: not a key of the robot description$"):
        merge_overrides(base, {"cable": {"ea": 2.0}}, at, "the robot description")
    with pytest.raises(FileError, match="^p.yaml: overrides.name: the robot description has a value here"):
        merge_overrides(base, {"name": {"x": 1}}, at, "the robot description")
    assert merge_overrides(base, None, at) == base


def test_assumptions_name_existing_keys_and_give_reasons():
    raw = {"a": {"b": 1}, "assumptions": {"a.b": "measured"}}
    at = Where(FileError, "f.yaml")
    assert check_assumptions(raw, at) == {"a.b": "measured"}
    with pytest.raises(FileError, match="^f.yaml: assumptions.a.c: names a key that does not exist$"):
        check_assumptions({**raw, "assumptions": {"a.c": "why"}}, at)
    with pytest.raises(FileError, match="^f.yaml: assumptions.a.b: needs a reason$"):
        check_assumptions({**raw, "assumptions": {"a.b": " "}}, at)


def test_read_yaml_names_the_file_on_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [unclosed\nb: 2\n")
    with pytest.raises(FileError) as exc:
        read_yaml(bad, "thing", FileError)
    assert str(exc.value).startswith(f"{bad}: invalid YAML: ") and "\n" not in str(exc.value)
    with pytest.raises(FileError, match=r"^cannot read thing .*none.yaml: .* \(try x\)$"):
        read_yaml(tmp_path / "none.yaml", "thing", FileError, " (try x)")
    assert read_yaml(_write(tmp_path / "ok.yaml", "a: 1\n"), "thing") == {"a": 1}


def _write(path, text):
    path.write_text(text)
    return path
