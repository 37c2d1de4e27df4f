"""Equilibrate a red cell at rest, then switch on the flow, measuring as it goes.

The README's default scene (`paper/rbc-opening`: two red cells in channels of plasma) first
without its body force for 500 steps, then with it for 500 more; every 100 steps the script
computes its own observable from the node positions: each cell's Taylor deformation index
D = (L - B)/(L + B) in the x-y plane, L and B the semi-axes of the ellipse with the nodes'
second moments in that plane. The step loop runs in Rust (`oif`); this file only decides
what happens between the steps.

    python3 -m pip install ./python
    python3 docs/examples/python/equilibrate_then_flow.py
"""

import numpy as np

import oif


def deformation_xy(points):
    """D = (L - B)/(L + B) of the nodes' second moments in the x-y plane."""
    c = points[:, :2] - points[:, :2].mean(axis=0)
    lam = np.linalg.eigvalsh(c.T @ c / len(c))
    long, short = np.sqrt(lam[1]), np.sqrt(lam[0])
    return (long - short) / (long + short)


def main(equilibrate=500, flow=500, every=100):
    # The scene's force, kept to switch it on later; the run starts without it.
    sim = oif.load("default", set={"fluid.body_force_density": (0.0, 0.0, 0.0)})
    force = (1e-3, 0.0, 0.0)
    rows = []
    for phase, steps in (("rest", equilibrate), ("flow", flow)):
        if phase == "flow":
            sim.set("fluid.body_force_density", force)
        for _ in range(steps // every):
            sim.step(every)
            d = {name: deformation_xy(sim.positions(name)) for name in sim.object_names()}
            x = sim.positions("uniform")[:, 0].mean()
            rows.append((phase, sim.steps, sim.time, x, d["uniform"], d["proportional"]))
    units = sim.units
    print(f"phase  step  time [{units['time']}]  centroid x [{units['length']}]  D uniform  D proportional")
    for phase, step, t, x, du, dp in rows:
        print(f"{phase:5} {step:5}  {t:9.1f}  {x:17.4f}  {du:9.5f}  {dp:14.5f}")
    return rows


if __name__ == "__main__":
    main()
