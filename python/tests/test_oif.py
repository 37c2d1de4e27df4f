"""The Python module `oif` (python/src/lib.rs over oif_scenarios::session): run with
`python3 -m pytest python/tests` after `python3 -m pip install ./python`."""

import os
import runpy
import sys

import numpy as np
import pytest

import oif

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# A capsule friction-coupled to a small periodic box: quick to step, with a fluid.
CAPSULE = """(
    fluid: (grid: (10, 10, 10), agrid: 1.0, tau: 1.0, density: 1.0, kinematic_viscosity: 0.1666666),
    coupling: friction(gamma: 0.2), integrator: verlet(damping: 0.0), dt: 0.5,
    objects: [(name: "capsule", mesh: icosphere(level: 2, radius: 2.5),
      place: (translate: (5.3, 4.8, 5.1)), deform: [scale(factors: (1.3, 1.0, 0.8))],
      moduli: [stretching(ks: 0.05), bending(kb: 0.005), local_area_proportional(kal: 0.05),
               volume_uniform(kv: 0.5)], mass: 1.0)],
    stop: steps(1000),
)"""


@pytest.fixture
def capsule(tmp_path):
    path = tmp_path / "capsule.ron"
    path.write_text(CAPSULE)
    return str(path)


def test_a_scene_loads_steps_and_reads_back_as_numpy(capsule):
    sim = oif.load(capsule)
    assert sim.object_names() == ["capsule"]
    x0 = sim.positions("capsule")
    assert x0.shape == (162, 3) and x0.dtype == np.float64
    assert sim.triangles("capsule").shape == (320, 3)
    assert sim.steps == 0 and sim.time == 0.0
    sim.step(10)
    assert sim.steps == 10 and sim.time == pytest.approx(5.0)
    x1 = sim.positions("capsule")
    # The deformed capsule relaxes towards its rest shape: the nodes move, the centroid
    # barely (no force drives it; the fluid it stirs drags it a little).
    assert np.abs(x1 - x0).max() > 1e-3
    assert np.linalg.norm(x1.mean(axis=0) - x0.mean(axis=0)) < 1e-3
    assert sim.velocities("capsule").shape == (162, 3)
    u = sim.fluid_velocity()
    assert u.shape == (10, 10, 10, 3)
    assert np.isfinite(u).all()


def test_a_set_between_steps_applies_from_the_next_step(capsule):
    sim = oif.load(capsule)
    sim.step(4)
    # The relaxing capsule stirs the fluid, but drives no net flow.
    assert abs(sim.fluid_velocity()[..., 0].mean()) < 1e-5
    sim.set("fluid.body_force_density", (1e-3, 0.0, 0.0))
    sim.step(20)
    u = sim.fluid_velocity()
    # The force drives the fluid along x, and the fluid drags the capsule along.
    assert u[..., 0].mean() > 1e-3
    assert sim.velocities("capsule")[:, 0].mean() > 0.0
    assert "body_force_density: (0.001, 0.0, 0.0)" in sim.text


def test_overrides_at_load_are_those_of_oif_run_set():
    sim = oif.load("default", set={"stop": "steps(3)", "record.vtk": False})
    assert sim.object_names() == ["uniform", "proportional"]
    assert sim.positions("uniform").shape == (670, 3)
    assert sim.fluid_velocity().shape == (70, 18, 35, 3)
    assert "steps(3)" in sim.text


def test_values_convert_to_ron():
    assert oif.ron((1, 2.5, True)) == "(1, 2.5, true)"
    assert oif.ron([1e-3, -0.0]) == "[0.001, -0.0]"
    assert oif.ron("steps(100)") == "steps(100)"
    with pytest.raises(oif.OifError, match="no RON form"):
        oif.ron(float("nan"))
    with pytest.raises(oif.OifError, match="no RON form"):
        oif.ron({"a": 1})


def test_errors_are_oif_errors_with_oifs_message(capsule):
    with pytest.raises(oif.OifError, match="no scene file `no/such-scene`"):
        oif.load("no/such-scene")
    with pytest.raises(oif.OifError, match=r"capsule\.ron:\d+:\d+"):
        oif.load(capsule, set={"dt": -1.0})
    sim = oif.load(capsule)
    with pytest.raises(oif.OifError, match="cannot change in a running state"):
        sim.set("fluid.grid", (12, 10, 10))
    with pytest.raises(oif.OifError, match="no object `cell`; the scene's objects: capsule"):
        sim.positions("cell")
    sim.step(2)
    assert sim.steps == 2, "a refused change changes nothing"


def test_an_unstable_step_raises_with_the_diagnosis(capsule):
    sim = oif.load(capsule, set={"objects[0].moduli[0].ks": 1e4})
    with pytest.raises(oif.OifError, match="unstable"):
        sim.step(200)


def test_a_checkpoint_holds_the_changed_scene(capsule, tmp_path):
    sim = oif.load(capsule)
    sim.step(3)
    sim.set("fluid.body_force_density", (1e-3, 0.0, 0.0))
    out = tmp_path / "steered"
    sim.checkpoint(str(out))
    for f in ("state.bin", "scene.ron", "run.json"):
        assert (out / "checkpoint" / f).is_file()
    assert "body_force_density: (0.001, 0.0, 0.0)" in (out / "checkpoint" / "scene.ron").read_text()


def test_the_documented_example_equilibrates_then_flows():
    path = os.path.join(ROOT, "docs", "examples", "python", "equilibrate_then_flow.py")
    example = runpy.run_path(path)
    rows = example["main"](equilibrate=200, flow=200, every=100)
    assert [r[0] for r in rows] == ["rest", "rest", "flow", "flow"]
    x = [r[3] for r in rows]
    # At rest the cell stays put; with the force it moves downstream.
    assert abs(x[1] - x[0]) < 1e-3
    assert x[3] - x[1] > 1e-2
    assert all(0.0 <= r[4] < 1.0 for r in rows)
