"""``plant.true_inertia_scale`` and ``plant.true_damping_scale``: the true plant's J and B
scaled continuously, the controllers on the nominal model; at the paper's PME points the
run is the PME variant's, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from aafo_bench.loop.build import make_plant, nominal_params
from aafo_bench.scenario.loader import load_all
from tests.test_cli import run_main, write_scenario


def _scenario(tmp_path, **edit):
    path = write_scenario(tmp_path / "s.yaml", "pd_eso__gait", edit)
    return load_all([path], [])[0]


def test_the_compiled_ankle_carries_the_scaled_j_and_b(tmp_path):
    sc = _scenario(tmp_path, **{"plant.true_inertia_scale": 1.2, "plant.true_damping_scale": 0.3})
    m = make_plant(sc).model
    assert m.body("foot").inertia[0] == pytest.approx(0.03 * 1.2, rel=1e-12)
    assert m.dof_damping[m.joint("ankle").dofadr[0]] == pytest.approx(0.38 * 0.3, rel=1e-12)
    assert m.jnt_stiffness[m.joint("ankle").id] == pytest.approx(5.0)
    nominal = nominal_params(sc)  # what the controller and the observer are given
    assert (nominal.inertia, nominal.damping) == (0.03, 0.38)


def test_scales_multiply_the_variants_factors(tmp_path):
    sc = _scenario(tmp_path, **{"plant.variant": "pme2", "plant.true_inertia_scale": 2.0,
                                "plant.true_damping_scale": 2.0})  # fmt: skip
    m = make_plant(sc).model
    assert m.body("foot").inertia[0] == pytest.approx(0.03 * 0.67 * 2.0, rel=1e-12)
    assert m.dof_damping[m.joint("ankle").dofadr[0]] == pytest.approx(0.38 * 0.5 * 2.0, rel=1e-12)


@pytest.mark.parametrize(
    ("variant", "scales"), [("pme1", (1.33, 1.0)), ("pme2", (0.67, 0.5))]
)  # fmt: skip
def test_a_pme_point_is_the_pme_variant_bit_for_bit(tmp_path, capsys, variant, scales):
    runs = {}
    for label, edit in {
        "variant": {"plant.variant": variant},
        "scales": {"plant.true_inertia_scale": scales[0], "plant.true_damping_scale": scales[1]},
    }.items():
        path = write_scenario(tmp_path / f"{label}.yaml", "pd_eso__gait",
                              {**edit, "duration_s": 0.4, "metrics.settle_s": 0.1})  # fmt: skip
        out = tmp_path / label
        rc, _, err = run_main(capsys, "run", str(path), "--out", str(out), "--no-record",
                              "--quiet", "--jobs", "1")  # fmt: skip
        assert rc == 0, err
        with np.load(out / "t1_pd_eso_gait" / "samples.npz") as npz:
            runs[label] = {k: npz[k] for k in npz.files}
    assert runs["variant"].keys() == runs["scales"].keys()
    for key, values in runs["variant"].items():
        assert values.tobytes() == runs["scales"][key].tobytes(), key
    assert np.ptp(runs["variant"]["angle"]) > 0.1  # a real run, not a constant


@pytest.mark.parametrize(
    ("key", "value"),
    [("plant.true_inertia_scale", 0.0), ("plant.true_inertia_scale", 1e3),
     ("plant.true_damping_scale", -0.1), ("plant.true_damping_scale", float("nan"))],
)  # fmt: skip
def test_out_of_range_scales_are_refused(tmp_path, capsys, key, value):
    path = write_scenario(tmp_path / "s.yaml", "pd_eso__gait", {key: value})
    rc, stdout, err = run_main(capsys, "run", str(path), "--out", str(tmp_path / "o"), "--quiet")
    assert stdout == ""
    assert rc == 2 and key.split(".")[1] in err, err
    assert not (tmp_path / "o").exists()
