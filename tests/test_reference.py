"""docs/reference.md against the parser: the same keys, the same required ones, the same defaults."""

import ast
import re
import tomllib
from dataclasses import fields

import numpy as np
import pytest
from conftest import ROOT

import aerialmanip_cg as am
from aerialmanip_cg.scenario import STATE_BLOCKS, parse_scenario


def page_tables() -> dict[str, dict[str, dict[str, str]]]:
    """section -> key -> {type, unit, default, range}, from the page's markdown tables."""
    text = (ROOT / "docs" / "reference.md").read_text()
    out = {}
    for section, body in re.findall(r"^### (.+?)\n(.*?)(?=^### |^## |\Z)", text, re.S | re.M):
        rows = [r for r in body.splitlines() if r.startswith("| ") and not r.startswith("| key") and "---" not in r]
        out[section] = {}
        for r in rows:
            key, typ, unit, default, rng = (c.strip() for c in r.strip("|").split("|"))
            out[section][key] = {"type": typ, "unit": unit, "default": default, "range": rng}
    return out


PARSED = {
    "top level": {"name", "description", "arm", "controller"},
    "[plant]": {f.name for f in fields(am.Plant)},
    "[controller_model]": {f.name for f in fields(am.Plant)},
    "[gains]": {f.name for f in fields(am.scenario.GAINS["paper"])},
    # The integral controller's own gains (its table on the page lists those beyond the paper's).
    '[gains] of controller "integral"': {f.name for f in fields(am.scenario.GAINS["integral"])}
    - {f.name for f in fields(am.scenario.GAINS["paper"])},
    "[limits]": {f.name for f in fields(am.Limits)},
    "[reference]": {"p_e0", "p", "psi", "sines"},
    "[[reference.sines]]": {f.name for f in fields(am.scenario.Sine)} - {"where"},
    "[wind]": {f.name for f in fields(am.scenario.Wind)} | {"severity"},
    "[[wind.gusts]]": {"start", "duration", "amplitude", "direction"},
    "[plant.drag]": {f.name for f in fields(am.scenario.Drag)},
    "[initial]": set(STATE_BLOCKS) | {"seed", "spread"},
    "[simulation]": {f.name for f in fields(am.scenario.Simulation)},
    "[plant.links]": {f.name for f in fields(am.scenario.Links)},
    "[rotors]": {f.name for f in fields(am.scenario.Rotors)},
    "[sensing]": {f.name for f in fields(am.scenario.Sensing)},
    "[uncertainty]": set(),  # dotted paths, not keys: the grammar of docs/campaigns.md
    "[requirements]": set(am.simulation.METRICS),
}
# The truth plant's tables, and the air's, are checked on the scenario that has them.
TRUTH_TABLES = {"plant.links": ("plant", "links"), "rotors": ("rotors",), "sensing": ("sensing",)}
AIR_TABLES = {"plant.drag": ("plant", "drag")}


def test_every_key_of_every_table_is_on_the_page():
    page = page_tables()
    assert set(page) == set(PARSED)
    for section, keys in PARSED.items():
        assert set(page[section]) == keys, section


# Sections of the page whose keys are another table's, in another scenario: (table, scenario file).
SECTION_TABLES = {'[gains] of controller "integral"': ("gains", "integral.toml")}


def _document(table: str, section: str = ""):
    name = "truth.toml" if table in TRUTH_TABLES else SECTION_TABLES.get(section, ("", "default.toml"))[1]
    name = "turbulence.toml" if table in AIR_TABLES else name
    return tomllib.loads((ROOT / "scenarios" / name).read_text())


def _table(doc: dict, table: str) -> dict:
    for part in {**TRUTH_TABLES, **AIR_TABLES}.get(table, (table,)):
        doc = doc[part]
    return doc


def _cases():
    for section, rows in page_tables().items():
        skipped = ("top level", "[controller_model]", "[[reference.sines]]", "[[wind.gusts]]", "[uncertainty]")
        if section in skipped + ("[requirements]",):
            continue
        table = SECTION_TABLES.get(section, (section.strip("[]"),))[0]
        for key, row in rows.items():
            yield pytest.param(table, key, row["default"], section, id=f"{section.strip('[]')}.{key}")


@pytest.mark.parametrize("table, key, default, section", list(_cases()))
def test_required_keys_and_defaults_match_the_parser(table, key, default, section):
    doc = _document(table, section)
    _table(doc, table).pop(key, None)
    if table == "simulation" and key in ("step",):  # the default step does not divide the duration
        doc[table]["duration"] = 20.0
    if default == "required":
        with pytest.raises(am.ScenarioError, match=f"missing key '{key}'"):
            parse_scenario(doc, "x.toml")
        return
    s = parse_scenario(doc, "x.toml")
    value = {
        "initial": s.initial,
        "simulation": s.simulation,
        "wind": s.wind,
        "reference": s.reference,
        "limits": s.limits,
        "gains": s.gains,
        "plant": s.plant,
        "plant.links": s.links,
        "rotors": s.rotors,
        "sensing": s.sensing,
        "plant.drag": s.drag,
    }[table]
    if table == "initial" and key in STATE_BLOCKS:
        i = STATE_BLOCKS.index(key)
        got = value.nominal[3 * i : 3 * i + 3]
    elif key == "spread":
        got = {} if not np.any(value.spread) else value.spread
    else:
        got = getattr(value, key)
    if default == "uniform rods":
        assert got is None and value.moments(s.plant.l)[1, 1] == value.mass[1] * s.plant.l[1] ** 2 / 12
        return
    if default.startswith("[0.0, ..., 0.0]"):
        default = str([0.0] * 18)
    expected = ast.literal_eval(default)
    if isinstance(got, tuple):
        got = list(got)
    assert (
        np.array_equal(
            np.asarray(got, dtype=object if isinstance(expected, (str, dict)) else float),
            np.asarray(expected, dtype=object if isinstance(expected, (str, dict)) else float),
        )
        or got == expected
    ), (key, got, expected)


def test_the_units_the_figures_print_are_the_page_s():
    """uncertainty.UNITS (the failure map's axis labels) against the page's unit column."""
    from aerialmanip_cg.uncertainty import UNITS

    page = page_tables()
    sections = {
        "plant": "[plant]",
        "controller_model": "[controller_model]",
        "gains": "[gains]",
        "limits": "[limits]",
        "wind": "[wind]",
        "links": "[plant.links]",
        "rotors": "[rotors]",
        "sensing": "[sensing]",
        "drag": "[plant.drag]",
    }
    for table, units in UNITS.items():
        for key, unit in units.items():
            if table == "reference":
                section = "[[reference.sines]]" if key in ("amplitude", "frequency", "phase") else "[reference]"
            elif table == "wind" and key in PARSED["[[wind.gusts]]"]:
                section = "[[wind.gusts]]"
            else:
                section = sections[table]
            rows = dict(page[section])
            if table == "gains":  # every controller's gains: the integral's own have their table
                rows.update(page['[gains] of controller "integral"'])
            assert rows[key]["unit"] == unit, (table, key)
