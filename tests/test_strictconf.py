"""strictconf: the one config reader of rssim generate and jcd train/study."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from strictconf import ConfigError, build, read_mapping


@dataclass(frozen=True)
class Item:
    name: str = ""
    weight: float = 1.0


@dataclass(frozen=True)
class Section:
    epochs: int = 400
    lr: float = 3e-4
    flag: bool = False
    crop: tuple[int, int] = (256, 256)
    parts: tuple[str, ...] = ()
    items: tuple[Item, ...] = ()
    extra: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Top:
    train: Section = field(default_factory=Section)


def test_good_values_are_typed():
    cfg = build(
        Top,
        {
            "train": {
                "epochs": 3,
                "lr": 1,
                "flag": True,
                "crop": [32, 16],
                "parts": ["a", "b"],
                "items": [{"name": "x", "weight": 2.5}],
                "extra": {"k": [1, 2]},
            }
        },
        "c.toml",
    )
    assert cfg.train == Section(3, 1, True, (32, 16), ("a", "b"), (Item("x", 2.5),), {"k": [1, 2]})
    assert build(Top, {}, "c.toml") == Top()


@pytest.mark.parametrize(
    "table, words",
    [
        ({"epochs": 2.7}, "c.toml [train] epochs: expected an integer, got 2.7"),
        ({"epochs": True}, "expected an integer"),
        ({"lr": True}, "[train] lr: expected a number, got True"),
        ({"lr": float("inf")}, "finite"),
        ({"lr": "3e-4"}, "expected a number"),
        ({"flag": 1}, "expected true or false"),
        ({"crop": [32.0, 32.0]}, "crop[0]: expected an integer"),
        ({"crop": ["a", "b"]}, "crop[0]: expected an integer"),
        ({"crop": [32]}, "crop: expected a list of 2"),
        ({"parts": "ab"}, "parts: expected a list"),
        ({"items": [{"nme": "x"}]}, "[items[0]]: unknown key 'nme' (known: name, weight)"),
        ({"extra": {"k": float("nan")}}, "finite"),
        ({"learning_rate": 1}, "c.toml [train]: unknown key 'learning_rate'"),
    ],
)
def test_bad_values_are_one_line_errors(table, words):
    with pytest.raises(ConfigError) as e:
        build(Top, {"train": table}, "c.toml")
    assert words in str(e.value) and "\n" not in str(e.value)


def test_files_that_are_not_configs(tmp_path):
    binary = tmp_path / "b.toml"
    binary.write_bytes(b"\xff\xfe\x00\x01")
    with pytest.raises(ConfigError, match="not a text file"):
        read_mapping(binary)
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    with pytest.raises(ConfigError, match="not a regular file"):
        read_mapping(folder)
    with pytest.raises(ConfigError, match="use a .toml"):
        read_mapping(tmp_path / "c.ini")
    broken = tmp_path / "c.toml"
    broken.write_text("[train\n")
    with pytest.raises(ConfigError, match="cannot parse config"):
        read_mapping(broken)
    for name, text in (
        ("c.json", '{"train": {"epochs": 3}}'),
        ("c.yaml", "train: {epochs: 3}\n"),
        ("d.toml", "[train]\nepochs = 3\n"),
    ):
        (tmp_path / name).write_text(text)
        assert build(Top, read_mapping(tmp_path / name), name).train.epochs == 3


def _laughs(levels: int) -> str:
    """YAML anchors that expand 9x a level: 9^levels strings from a few hundred bytes."""
    lines = ['l0: &l0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, levels + 1):
        lines.append(f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    "name, text, words",
    [
        # #37: JSON and YAML kept the last of two equal keys (TOML refuses them)
        ("dup.json", '{"a": 1, "b": {"c": 2, "c": 3}}', "key 'c' given twice"),
        ("dup.yaml", "a: 1\nb:\n  c: 2\n  c: 3\n", "key 'c' given twice"),
        # billion laughs: ~400 bytes ran past 120 s and 700 MB in the generator
        ("laughs.yaml", _laughs(9), "more than 100000 values"),
        ("intkey.yaml", "1: 2\n", "key 1 is not a string"),
        ("deep.json", '{"a": ' + "[" * 950 + "]" * 950 + "}", "nested deeper than 64"),
    ],
)
def test_hostile_files_are_one_line_errors_before_any_work(tmp_path, name, text, words):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ConfigError, match=words) as e:
        read_mapping(path)
    assert str(path) in str(e.value) and "\n" not in str(e.value)


def test_anchors_within_bounds_still_read(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text("base: &b {x: 1}\ncopy: *b\nsmall: " + "[1, 2]\n")
    assert read_mapping(path) == {"base": {"x": 1}, "copy": {"x": 1}, "small": [1, 2]}


def test_an_integer_no_float_holds_is_one_short_line():
    """#37: a 400-digit integer for a float field raised OverflowError; its echo is cut."""

    @dataclass(frozen=True)
    class F:
        x: float = 0.0

    with pytest.raises(ConfigError, match="out of range") as e:
        build(F, {"x": 10**400}, "c.toml [t]")
    assert len(str(e.value)) < 150
