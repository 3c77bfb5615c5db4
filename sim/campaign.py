"""A campaign: a TOML file of groups of runs (grids and seeded random draws of Variants over
scenarios and controllers) and the pass rules their metrics are judged by.

    name = "envelope-quick"                 # optional; default: the file's stem
    description = "..."
    controllers = ["c"]                     # default for every group
    timeout_s = 300                         # wall-time limit of one run
    heatmaps = [["mu", "box_push_peak_n"]]  # pairs of row columns: success rate over them

    [rules]                                 # metric = "OP VALUE", OP one of <= < >= > == !=
    box_dropped = "== false"
    box_slip_mm = "<= 3"

    [[group]]
    name = "friction"
    scenarios = ["optimized"]
    duration = 9.0                          # optional [s]
    grid = { mu = [0.12, 0.2], noise = ["none", "typical"] }   # every combination
    fixed = { latency_ms = 0 }              # the same in every run
    rules = { box_slip_mm = "<= 5" }        # added to / replacing the campaign's rules
    inherit_rules = true                    # false: only the group's own rules

    [[group]]
    name = "random"
    scenarios = ["push-box", "optimized"]
    draws = 20                              # seeded random variants
    draw_seed = 1
    random = { mu = { uniform = [0.15, 0.6] }, push_direction = { choice = "grid26" } }

Values of `push_direction` may be "grid26": the 26 directions of a 3x3x3 grid (unit vectors).
Expansion is deterministic: the same file gives the same runs with the same ids and keys, so
`--resume` can tell which are done.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import operator
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sim import controllers, scenarios
from sim.variant import Variant, VariantError

ROOT = Path(__file__).resolve().parent.parent
CAMPAIGNS = ROOT / "campaigns"
GRID26 = tuple(
    tuple(float(c) / math.sqrt(i * i + j * j + k * k) for c in (i, j, k))
    for i, j, k in itertools.product((-1, 0, 1), repeat=3)
    if (i, j, k) != (0, 0, 0)
)
OPS = {"<=": operator.le, "<": operator.lt, ">=": operator.ge, ">": operator.gt, "==": operator.eq, "!=": operator.ne}


class CampaignError(ValueError):
    """The campaign file is invalid; the message names the entry."""


@dataclass(frozen=True)
class Rule:
    metric: str
    op: str
    value: float | bool

    def passes(self, row: dict) -> bool:
        """A missing or null metric fails every rule (a run that cannot show it did not pass)."""
        v = row.get(self.metric)
        if v is None or (isinstance(v, float) and math.isnan(v)):
            return False
        return bool(OPS[self.op](v, self.value))

    def __str__(self) -> str:
        return f"{self.metric} {self.op} {json.dumps(self.value)}"


@dataclass(frozen=True)
class Run:
    run_id: str  # group-index, stable for the file
    group: str
    scenario: str
    controller: str
    variant: Variant
    duration: float | None
    rules: tuple[Rule, ...]

    @property
    def key(self) -> str:
        """Hash of what the run computes (scenario, controller, variant, duration)."""
        d = {"s": self.scenario, "c": self.controller, "v": self.variant.to_dict(), "d": self.duration}
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


@dataclass
class Campaign:
    name: str
    description: str
    runs: list[Run]
    rules: tuple[Rule, ...]
    timeout_s: float
    heatmaps: list[tuple[str, str]]
    source: dict = field(default_factory=dict)  # the TOML as read

    def as_run(self) -> dict:
        """campaign.json: the file as read and every run it expanded to."""
        return {
            "name": self.name,
            "description": self.description,
            "timeout_s": self.timeout_s,
            "rules": [str(r) for r in self.rules],
            "heatmaps": [list(h) for h in self.heatmaps],
            "source": self.source,
            "runs": [
                {"run_id": r.run_id, "key": r.key, "group": r.group, "scenario": r.scenario,
                 "controller": r.controller, "duration": r.duration, "variant": r.variant.to_dict(),
                 "rules": [str(x) for x in r.rules]}
                for r in self.runs
            ],
        }  # fmt: skip


def find(name_or_path: str) -> Path:
    """campaigns/NAME.toml, or a path to a TOML file."""
    p = Path(name_or_path)
    if p.suffix == ".toml" and p.exists():
        return p
    q = CAMPAIGNS / f"{name_or_path}.toml"
    if q.exists():
        return q
    known = ", ".join(sorted(f.stem for f in CAMPAIGNS.glob("*.toml")))
    raise CampaignError(f"no campaign {name_or_path!r}: not a .toml file, and not one of: {known}")


def load(name_or_path: str) -> Campaign:
    path = find(name_or_path)
    try:
        d = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"{path}: {exc}") from None
    return parse(d, default_name=path.stem)


def _rules(table: dict, where: str) -> dict[str, Rule]:
    out = {}
    for metric, text in table.items():
        parts = str(text).split(None, 1)
        if len(parts) != 2 or parts[0] not in OPS:
            raise CampaignError(f"{where}.{metric}: {text!r} must be 'OP VALUE' with OP one of {' '.join(OPS)}")
        try:
            value = json.loads(parts[1])
        except json.JSONDecodeError:
            raise CampaignError(f"{where}.{metric}: {parts[1]!r} is not a number, true or false") from None
        if not isinstance(value, (int, float)):
            raise CampaignError(f"{where}.{metric}: {parts[1]!r} is not a number, true or false")
        out[metric] = Rule(metric, parts[0], value)
    return out


def _values(name: str, values) -> list:
    if name == "push_direction" and values == "grid26":
        return list(GRID26)
    if not isinstance(values, list) or not values:
        raise CampaignError(f"grid.{name}: a non-empty list of values (or 'grid26' for push_direction)")
    return [v for item in values for v in (GRID26 if item == "grid26" else [item])]


def _draw(rng: np.random.Generator, name: str, how: dict):
    if not isinstance(how, dict) or len(how) != 1:
        raise CampaignError(
            f"random.{name}: one of {{uniform = [lo, hi]}}, {{choice = [...]}}, {{integers = [lo, hi]}}"
        )
    ((kind, arg),) = how.items()
    if kind == "uniform":
        return float(rng.uniform(float(arg[0]), float(arg[1])))
    if kind == "integers":
        return int(rng.integers(int(arg[0]), int(arg[1]) + 1))
    if kind == "choice":
        options = _values(name, arg)
        return options[int(rng.integers(len(options)))]
    raise CampaignError(f"random.{name}: unknown draw {kind!r}; use uniform, integers or choice")


def _variant(fields: dict, where: str) -> Variant:
    try:
        return Variant.from_dict(fields)
    except (VariantError, TypeError) as exc:
        raise CampaignError(f"{where}: {exc}") from None


def parse(d: dict, default_name: str = "campaign") -> Campaign:
    known = {"name", "description", "controllers", "timeout_s", "heatmaps", "rules", "group"}
    if set(d) - known:
        raise CampaignError(f"unknown key(s) {', '.join(sorted(set(d) - known))}; allowed: {', '.join(sorted(known))}")
    base_rules = _rules(d.get("rules", {}), "rules")
    default_controllers = d.get("controllers", ["c"])
    runs: list[Run] = []
    groups = d.get("group", [])
    if not groups:
        raise CampaignError("no [[group]]: a campaign needs at least one group of runs")
    names = set()
    for g in groups:
        allowed = {
            "name",
            "scenarios",
            "controllers",
            "duration",
            "grid",
            "fixed",
            "random",
            "draws",
            "draw_seed",
            "rules",
            "inherit_rules",
        }
        gname = g.get("name")
        if not gname or gname in names:
            raise CampaignError(f"group {gname!r}: every group needs a unique name")
        names.add(gname)
        if set(g) - allowed:
            raise CampaignError(f"group {gname}: unknown key(s) {', '.join(sorted(set(g) - allowed))}")
        for s in g.get("scenarios", []):
            if s not in scenarios.SCENARIOS:
                raise CampaignError(
                    f"group {gname}: unknown scenario {s!r}; choose from: {', '.join(scenarios.SCENARIOS)}"
                )
        if not g.get("scenarios"):
            raise CampaignError(f"group {gname}: scenarios is empty")
        ctls = g.get("controllers", default_controllers)
        for c in ctls:
            if c not in controllers.names():
                raise CampaignError(
                    f"group {gname}: unknown controller {c!r}; choose from: {', '.join(controllers.names())}"
                )
        inherited = base_rules if g.get("inherit_rules", True) else {}
        rules = tuple({**inherited, **_rules(g.get("rules", {}), f"group {gname}.rules")}.values())
        fixed = dict(g.get("fixed", {}))
        grid = {k: _values(k, v) for k, v in g.get("grid", {}).items()}
        variants = []
        for combo in itertools.product(*grid.values()) if grid else [()]:
            variants.append({**fixed, **dict(zip(grid, combo))})
        if "draws" in g:
            rng = np.random.default_rng(int(g.get("draw_seed", 0)))
            draws = [{k: _draw(rng, k, how) for k, how in g.get("random", {}).items()} for _ in range(int(g["draws"]))]
            variants = [{**v, **r} for v in variants for r in draws]
        duration = g.get("duration")
        if duration is not None and not (isinstance(duration, (int, float)) and 0 < duration <= 3600):
            raise CampaignError(f"group {gname}: duration {duration!r} must be in (0, 3600] s")
        k = 0
        for scenario in g["scenarios"]:
            for ctl in ctls:
                for fields_ in variants:
                    v = _variant(fields_, f"group {gname}")
                    runs.append(Run(f"{gname}-{k:04d}", gname, scenario, ctl, v, duration, rules))
                    k += 1
    keys = [r.key for r in runs]
    if len(set(keys)) != len(keys):
        dup = next(r for r in runs if keys.count(r.key) > 1)
        raise CampaignError(f"run {dup.run_id} is the same run as another one (same scenario, controller and variant)")
    heatmaps = [tuple(h) for h in d.get("heatmaps", [])]
    if any(len(h) != 2 for h in heatmaps):
        raise CampaignError("heatmaps: a list of [x_column, y_column] pairs")
    return Campaign(
        d.get("name", default_name),
        d.get("description", ""),
        runs,
        tuple(base_rules.values()),
        float(d.get("timeout_s", 600.0)),
        heatmaps,
        d,
    )
