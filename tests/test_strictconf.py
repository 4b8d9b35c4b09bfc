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
