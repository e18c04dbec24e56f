"""The sweep file: parsing, validation (every error names the key and what is allowed) and the
samples it draws (a pure function of the file and its seed)."""

from __future__ import annotations

import numpy as np
import pytest

from ropewind.cli import EXIT_BAD_INPUT, main
from ropewind.exceptions import ScenarioError
from ropewind.sim.scenario import default_scenario
from ropewind.sweep import load_sweep, sweep_from_dict

ISSUE_EXAMPLE = """\
scenario = "default"
samples = 20
seed = 7
frames = ["fs", "pt"]
t_end_s = 20.0
[vary]
"rope.tension_N" = { uniform = [4.0, 7.0] }
"faults.mass_scale" = { normal = [1.0, 0.03] }
"motion.v_max_m_s" = { choice = [0.05, 0.07] }
"rods[0].base" = { jitter_m = 0.005 }
"""
JITTER_TOL_M = 1e-12


@pytest.fixture(scope="module")
def base():
    return default_scenario()


def write(tmp_path, text: str, name: str = "sweep.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def sweep(vary: dict, **top):
    """A sweep dict of the default scenario: 3 samples, seed 1, FS only, unless ``top`` says."""
    return {"samples": 3, "seed": 1, "frames": ["fs"], **top, "vary": vary}


def test_the_issues_example_parses_and_draws_in_range(tmp_path, base):
    spec = load_sweep(write(tmp_path, ISSUE_EXAMPLE))
    assert spec.samples == 20 and spec.frames == ("fs", "pt") and spec.t_end_s == 20.0
    assert spec.keys == ("rope.tension_N", "faults.mass_scale", "motion.v_max_m_s",
                         "rods[0].base")  # fmt: skip
    assert spec.runs == 40 and len(spec.values) == 20 and len(spec.scenarios) == 20
    tension, mass, v_max, rod_base = (
        np.array(c, dtype=object) for c in zip(*spec.values, strict=True)
    )
    assert all(4.0 <= t <= 7.0 for t in tension)
    assert len(set(tension)) == 20  # drawn, not repeated
    assert set(v_max) <= {0.05, 0.07} and len(set(v_max)) == 2
    offsets = np.array([np.subtract(b, base.rods[0].base) for b in rod_base], dtype=float)
    assert np.all(np.linalg.norm(offsets, axis=1) <= 0.005 + JITTER_TOL_M)
    assert np.all(np.linalg.norm(offsets, axis=1) > 0)
    assert 0.9 < np.mean(mass.astype(float)) < 1.1
    # the sample's scenario holds the sample's values; the rest is the base scenario
    sc, row = spec.scenarios[3], spec.values[3]
    assert sc.rope.tension_N == row[0] and sc.faults.mass_scale == row[1]
    assert sc.motion.v_max_m_s == row[2]
    np.testing.assert_array_equal(sc.rods[0].base, row[3])
    np.testing.assert_array_equal(sc.rods[1].base, base.rods[1].base)
    assert sc.rope.spool_radius_m == base.rope.spool_radius_m


def test_the_same_seed_gives_the_same_samples_another_seed_others(tmp_path):
    a = load_sweep(write(tmp_path, ISSUE_EXAMPLE, "a.toml")).values
    b = load_sweep(write(tmp_path, ISSUE_EXAMPLE, "b.toml")).values
    c = load_sweep(write(tmp_path, ISSUE_EXAMPLE.replace("seed = 7", "seed = 8"), "c.toml")).values
    assert a == b
    assert a != c


def test_a_grid_alone_is_its_own_size_and_with_random_keys_cycles():
    g = sweep_from_dict(
        {
            "seed": 0,
            "frames": ["pt"],
            "vary": {
                "motion.v_max_m_s": {"grid": [0.05, 0.07]},
                "rope.tension_N": {"grid": [4.0, 5.0, 6.0]},
            },
        }
    )
    assert g.samples == 6
    assert g.values == ((0.05, 4.0), (0.05, 5.0), (0.05, 6.0), (0.07, 4.0), (0.07, 5.0),
                        (0.07, 6.0))  # fmt: skip
    m = sweep_from_dict(
        sweep(
            {
                "faults.friction_coulomb_Nm[1]": {"grid": [0.0, 0.2]},
                "rope.tension_N": {"uniform": [4.0, 7.0]},
            },
            samples=4,
        )
    )
    assert [r[0] for r in m.values] == [0.0, 0.2, 0.0, 0.2]
    assert list(m.scenarios[1].faults.friction_coulomb_Nm) == [0.0, 0.2, 0, 0, 0, 0, 0]


def test_a_scenario_file_is_relative_to_the_sweep_file(tmp_path):
    sub = tmp_path / "cells"
    sub.mkdir()
    (sub / "my.toml").write_text(
        "[path]\npoints = [[0.5, 0.2, -0.1], [0.55, 0.2, -0.1], [0.6, 0.22, -0.1], "
        "[0.65, 0.25, -0.1]]\n[[rods]]\nbase = [0.6, 0.3, -0.3]\naxis = [0, 0, 1]\n"
        "length_m = 0.3\nradius_m = 0.015\n[rope]\ntension_N = 5.0\n"
    )
    text = 'scenario = "my.toml"\nsamples = 2\nseed = 3\n[vary]\n'
    text += '"rope.tension_N" = { uniform = [4.0, 6.0] }\n'
    spec = load_sweep(write(sub, text))
    assert spec.scenario.name == "my" and len(spec.scenarios[0].rods) == 1
    assert spec.scenario_ref == "my.toml"


@pytest.mark.parametrize(
    ("data", "key", "words"),
    [
        (sweep({"rope.tension": {"uniform": [4.0, 7.0]}}), 'vary."rope.tension"',
         ["unknown key 'tension'", "did you mean 'tension_N'", "Allowed keys"]),
        (sweep({"ropes.tension_N": {"uniform": [4.0, 7.0]}}), 'vary."ropes.tension_N"',
         ["unknown table 'ropes'", "Allowed tables"]),
        (sweep({"tension_N": {"uniform": [4.0, 7.0]}}), 'vary."tension_N"',
         ["not a dotted scenario key", "rods[0].base"]),
        (sweep({"rods.base": {"jitter_m": 0.01}}), 'vary."rods.base"', ["rods[i].base"]),
        (sweep({"rods[3].base": {"jitter_m": 0.01}}), 'vary."rods[3].base"',
         ["3 rods", "rods[0] to rods[2]"]),
        (sweep({"faults.friction_coulomb_Nm[7]": {"grid": [0.1]}}),
         'vary."faults.friction_coulomb_Nm[7]"', ["allowed elements 0..6"]),
        (sweep({"orientation.frame": {"choice": ["fs", "pt"]}}), 'vary."orientation.frame"',
         ["'frames' key"]),
        (sweep({"rope.tension_N": {"beta": [1, 2]}}), 'vary."rope.tension_N"',
         ["one distribution", "uniform", "jitter_m"]),
        (sweep({"rope.tension_N": {"uniform": [4.0, 7.0], "normal": [5, 1]}}),
         'vary."rope.tension_N"', ["one distribution"]),
        (sweep({"rope.tension_N": {"uniform": [7.0, 4.0]}}), 'vary."rope.tension_N"',
         ["low < high"]),
        (sweep({"rope.tension_N": {"normal": [5.0, 0.0]}}), 'vary."rope.tension_N"',
         ["std > 0"]),
        (sweep({"rope.tension_N": {"choice": []}}), 'vary."rope.tension_N"', ["non-empty list"]),
        (sweep({"rope.tension_N": {"jitter_m": 0.01}}), 'vary."rope.tension_N"',
         ["jitter_m moves a point", "rods[i].base", "rope.anchor"]),
        (sweep({"rope.anchor": {"jitter_m": -1.0}}), 'vary."rope.anchor"', ["> 0"]),
        # a value out of range: the end of a uniform, a listed value, a drawn normal value
        (sweep({"rope.tension_N": {"uniform": [4.0, 700.0]}}), 'vary."rope.tension_N"',
         ["700.0", "rope.tension_N", "allowed: (0, 18.67] N"]),
        (sweep({"motion.v_max_m_s": {"choice": [0.07, -1.0]}}), 'vary."motion.v_max_m_s"',
         ["-1.0", "motion.v_max_m_s", "allowed"]),
        (sweep({"faults.mass_scale": {"normal": [1.0, 1.0]}}, samples=50),
         'vary."faults.mass_scale"', ["sample", "allowed: [0.5, 2]", "narrow the distribution"]),
        (sweep({"robot.plant": {"choice": ["rigid", "soft"]}}), 'vary."robot.plant"',
         ["soft", "robot.plant"]),
        ({**sweep({"rope.tension_N": {"uniform": [4.0, 7.0]}}), "sample": 3}, "sample",
         ["did you mean 'samples'", "Allowed keys"]),
        ({"seed": 1, "vary": {"rope.tension_N": {"uniform": [4.0, 7.0]}}}, "samples",
         ["is required"]),
        (sweep({"rope.tension_N": {"uniform": [4.0, 7.0]}}, samples=0), "samples", ["1..100000"]),
        (sweep({"rope.tension_N": {"uniform": [4.0, 7.0]}}, seed=-1), "seed", ["integer"]),
        (sweep({"rope.tension_N": {"uniform": [4.0, 7.0]}}, frames=["fs", "xx"]), "frames",
         ["['fs', 'pt']"]),
        (sweep({"rope.tension_N": {"uniform": [4.0, 7.0]}}, t_end_s=0), "t_end_s", ["> 0"]),
        (sweep({}), "vary", ["is required", "at least one"]),
        (sweep({"rope.tension_N": {"grid": [4.0, 5.0]}}, samples=3), "samples",
         ["every varied key is a grid", "must be 2"]),
        (sweep({"rope.tension_N": {"grid": [4.0, 5.0]}, "faults.mass_scale":
                {"uniform": [0.9, 1.1]}}, samples=3), "samples", ["multiple of the grid's 2"]),
        (sweep({"rope.tension_N": {"uniform": [4.0, 7.0]}}, scenario="nowhere.toml"),
         "scenario", ["not found", "nowhere.toml", '"default"']),
    ],
)  # fmt: skip
def test_every_error_names_the_key_and_what_is_allowed(tmp_path, data, key, words):
    with pytest.raises(ScenarioError) as info:
        sweep_from_dict(data, tmp_path / "sweep.toml")
    e = info.value
    assert e.key == key, str(e)
    assert e.file == str(tmp_path / "sweep.toml")
    for w in words:
        assert w in str(e), (w, str(e))


def test_bad_files(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read the sweep file"):
        load_sweep(tmp_path / "missing.toml")
    with pytest.raises(ScenarioError, match="not a valid TOML file"):
        load_sweep(write(tmp_path, "samples = = 3\n"))


def test_the_command_exits_2_with_one_paragraph_naming_the_key(tmp_path, capsys):
    p = write(tmp_path, 'samples = 2\nseed = 1\n[vary]\n"rope.tension_N" = { uniform = [1, 99] }\n')
    code = main(["sweep", str(p), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT
    assert "rope.tension_N" in err and "allowed" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()  # nothing written for bad input


def _imports(package_file: str) -> list[tuple[str, str]]:
    """(module file, imported name) of every import in the package of ``package_file``."""
    import ast
    from pathlib import Path

    found = []
    for path in Path(package_file).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom | ast.Import):
                names = [node.module] if isinstance(node, ast.ImportFrom) else []
                names += [a.name for a in node.names]
                found += [(path.name, n) for n in names if n]
    return found


def test_the_sweep_layer_sits_above_the_report_and_below_the_command_line():
    """ropewind.sweep imports sim and the report's page style (its report module only), never
    the command line or the viewer; the report and sim never import the sweep layer."""
    import ropewind.report
    import ropewind.sim
    import ropewind.sweep

    mine = _imports(ropewind.sweep.__file__)
    assert not [m for m in mine if m[1].startswith(("ropewind.cli", "ropewind.viewer"))], mine
    above_sim = ("ropewind.report", "ropewind.plotting")
    assert {f for f, n in mine if n.startswith(above_sim)} <= {"report.py"}
    for pkg in (ropewind.report.__file__, ropewind.sim.__file__):
        assert not [m for m in _imports(pkg) if m[1].startswith("ropewind.sweep")]


def test_the_shipped_robustness_sweep_loads():
    """docs/sweep.md's sweep file is valid: 200 samples of the default scenario, both frames."""
    from pathlib import Path

    import ropewind

    f = Path(ropewind.__file__).parent / "scenarios" / "robustness_sweep.toml"
    spec = load_sweep(f)
    assert len(spec.values) == 200 and tuple(spec.frames) == ("fs", "pt")
    assert "faults.payload_kg" in spec.keys
