"""Shared test helpers."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
MODELS = ROOT / "models"

# A shell without job control starts a background command with SIGINT ignored (POSIX), and
# the commands the tests start would inherit that: Ctrl-C would then do nothing to them.
# The signal tests are about the commands' handling of a Ctrl-C that reaches them, so the
# test process restores Python's handler, which exec resets to the default in a child.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

# MJCF elements that define something and so must carry a name.
NAMED_TAGS = {
    "body",
    "joint",
    "geom",
    "site",
    "camera",
    "light",
    "motor",
    "general",
    "dcmotor",
    "position",
    "connect",
    "weld",
    "fixed",
    "spatial",
    "jointpos",
    "jointvel",
    "actuatorpos",
    "actuatorfrc",
    "tendonpos",
}


def unnamed_elements(root, inside_ref: bool = False) -> list[str]:
    """Tags of defining elements without a name. Children of ``default`` (templates) and
    of tendons (references to joints and sites) are not definitions."""
    out = []
    for child in root:
        ref = inside_ref or root.tag in ("default", "fixed", "spatial")
        if child.tag in NAMED_TAGS and not ref and not child.get("name"):
            out.append(child.tag)
        out += unnamed_elements(child, ref)
    return out


@pytest.fixture
def root() -> Path:
    return ROOT


def nominal_plant():
    """The paper's nominal plant as the controllers receive it (``api.NominalPlant``)."""
    from aafo_bench.api import NominalPlant
    from aafo_bench.params import DNSEA, NOMINAL_ANKLE

    p = NOMINAL_ANKLE
    return NominalPlant(p.inertia, p.damping, p.stiffness, DNSEA.four_bar())


def paper_mpc(**settings):
    """The paper's MPC (``controllers.mpc``) with the given settings, on the nominal plant."""
    from aafo_bench.builtin.mpc import MPCSettings, build_mpc

    cfg = MPCSettings(**settings)
    return build_mpc(cfg, nominal_plant(), 1.0 / cfg.rate_hz)


@pytest.fixture(scope="session")
def shipped():
    """``shipped(table)``: each shipped scenario of ``scenarios/<table>`` run as ``run``
    runs it (a replicated scenario's metrics are its replicates' means), once per session
    and on every core: ``{name: metrics}``. Shared by the table and robustness tests."""
    from aafo_bench.loop.execute import run_many
    from aafo_bench.outputs.reproduce import check_grid
    from aafo_bench.scenario.loader import load_all

    cache: dict[str, dict[str, dict]] = {}

    def get(table: str) -> dict[str, dict]:
        if table not in cache:
            scenarios = load_all([SCENARIOS / table])
            check_grid(table, scenarios)
            cache[table] = {scenarios[i].name: m for i, m in run_many(scenarios, None)}
        return cache[table]

    return get
