"""oif from Python: load a scene, step it, read its state as numpy arrays, change it between steps.

    import oif
    sim = oif.load("paper/rbc-opening", set={"stop": "steps(2000)"})
    sim.step(500)                                   # the step loop runs in Rust
    x = sim.positions("uniform")                    # (nodes, 3) numpy array, scene units
    sim.set("fluid.body_force_density", (5e-4, 0.0, 0.0))
    sim.checkpoint("out/steered")                   # `oif resume out/steered` continues it

`load` takes a built-in scene's name or a `.ron` file and the overrides of `oif run --set`
(`{"PATH": VALUE}`); `set` changes one field between steps, as `oif resume --set` does (a field
a running state can take). A VALUE is RON text when it is a `str` (`"steps(100)"`; a RON string
is `'"file.ron"'`), else a Python number, bool, tuple (a RON tuple) or list (a RON list).
Errors are `oif.OifError`, carrying oif's message (file, line, object, step, hint).
"""

from ._oif import OifError, Simulation, load, ron

__all__ = ["OifError", "Simulation", "load", "ron"]
