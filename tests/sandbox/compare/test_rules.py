"""The particle model's collision rules live in one table: the parser's choices and
help, ``compare.json``'s records and the figures' labels read it, and no other module
tests a rule's name."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from sandbox.app.parser import COMMANDS
from sandbox.compare.rules import COLLISION_RULES, DEFAULT_RULE, collision_rule, rules_help
from sandbox.errors import ConfigError

ROOT = Path(__file__).resolve().parents[3]


def test_the_parser_offers_the_tables_rules_with_its_words() -> None:
    option = COMMANDS["compare"].option("--particle-collisions")
    assert option.choices == tuple(COLLISION_RULES)
    assert option.default == DEFAULT_RULE
    assert option.help == rules_help()
    for rule in COLLISION_RULES.values():
        assert rule.help in option.help


def test_an_unknown_rule_is_one_line_naming_the_choices() -> None:
    with pytest.raises(ConfigError, match="batch, depth, disks, forecast"):
        collision_rule("bogus")


def test_the_rules_agree_with_what_they_say() -> None:
    """One particle a grain wherever grains meet by their own depths or as disks; the
    forecast's members run the hard-disk gas."""
    for rule in COLLISION_RULES.values():
        if rule.by_depth or rule.disks or rule.member:
            assert rule.copies == 1, rule.name
        if rule.member is not None:
            assert rule.members > 1 and COLLISION_RULES[rule.member].disks
    assert COLLISION_RULES[DEFAULT_RULE].label == ""


def _name_tests(path: Path) -> list[str]:
    """Comparisons of a value with a rule's name (``x == "disks"``, ``x in ("depth",
    ...)``) in one module."""
    names = set(COLLISION_RULES) - {"batch"}  # "batch" is also a trajectory column
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.Compare):
            continue
        for c in node.comparators:
            consts = c.elts if isinstance(c, ast.Tuple | ast.List | ast.Set) else [c]
            if any(isinstance(k, ast.Constant) and k.value in names for k in consts):
                found.append(f"{path.name}:{node.lineno}")
    return found


def test_no_module_but_the_table_tests_a_rules_name() -> None:
    found = [
        hit
        for p in sorted((ROOT / "sandbox").rglob("*.py"))
        if p.name != "rules.py"
        for hit in _name_tests(p)
    ]
    assert not found, found
