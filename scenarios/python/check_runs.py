"""Checks oif run folders with the real VTK reader (run by scenarios/tests/python_readers.rs).

    python3 check_runs.py RUN_DIR [RUN_DIR ...]

For every run folder: reads every `.pvd` and every file it lists with VTK's XML readers through
`oif_run`, checks point and cell counts against `summary.json`, the last frame's object area
and volume (from the `.vtp` triangles) and fluid mass (from the `.vti` densities) against the
summary, the units of the VTK arrays, of `summary.json` and of every `series.csv` column, and the
series' last row against the summary. Prints one line per folder; exits 1 on the first
mismatch, 2 when a Python module is missing (with the command that installs them).
"""

import math
import os
import re
import sys

SETUP = "python3 -m pip install -r scenarios/python/requirements.txt"

try:
    import numpy as np
    import vtkmodules.vtkIOXML  # noqa: F401  (the VTK wheel)
except ImportError as e:
    print(f"missing Python module: {e.name}; set up with `{SETUP}`", file=sys.stderr)
    sys.exit(2)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import oif_run  # noqa: E402


class Mismatch(Exception):
    pass


def expect(cond, what):
    if not cond:
        raise Mismatch(what)


def close(a, b, rel, what):
    expect(
        math.isclose(a, b, rel_tol=rel, abs_tol=rel * 1e-12),
        f"{what}: {a!r} from the files, {b!r} in summary.json",
    )


def safe(name):
    return re.sub(r"[^A-Za-z0-9_-]", "_", name)


def check_units(frame, expected, where):
    for name, unit in expected.items():
        got = frame["units"].get(name)
        expect(got == unit, f"{where}: unit of `{name}` is {got!r}, expected {unit!r}")
    for name in list(frame["point_data"]) + list(frame["cell_data"]):
        expect(name in frame["units"], f"{where}: array `{name}` has no unit")


def check(folder):
    run = oif_run.Run(folder)
    s = run.summary
    units = s["units"]
    L, T, M = units["length"], units["time"], units["mass"]
    qu = s["quantity_units"]
    expect(qu["objects.area"] == f"{L}^2" and qu["time"] == T, "summary quantity_units")
    objects = {safe(o["name"]): o for o in s["objects"]}
    by_name = {o["name"]: o for o in s["objects"]}
    cols = run.collections()
    # The `table` layout: one collection per population (a template's copies, or one
    # written-out object), named in cells.csv's `template` column (empty: the cell's own).
    populations = None
    if run.cells is not None:
        populations = {}
        for cell, template in zip(run.cells["cell"], run.cells["template"]):
            members = populations.setdefault(safe(template or cell), [])
            if cell not in members:
                members.append(cell)
        expected_cols = set(populations)
    else:
        expected_cols = set(objects)
    expected_cols |= {"fluid"} if s["fluid"] else set()
    expect(set(cols) == expected_cols, f"collections {sorted(cols)} vs {sorted(expected_cols)}")
    files = 0
    for name, frames in cols.items():
        expect(frames, f"{name}.pvd lists no file")
        expect(
            math.isclose(frames[-1][0], s["time"], rel_tol=1e-12, abs_tol=1e-300),
            f"{name}.pvd ends at t = {frames[-1][0]}, the run at {s['time']}",
        )
        for i, (t, path) in enumerate(frames):
            f = oif_run.read_frame(path)
            files += 1
            where = os.path.basename(path)
            if name == "fluid":
                fl = s["fluid"]
                nx, ny, nz = fl["grid"]
                expect(f["dimensions"] == (nx, ny, nz), f"{where}: dimensions {f['dimensions']}")
                rho = f["point_data"]["density"]
                u = f["point_data"]["velocity"]
                b = f["point_data"]["boundary"]
                expect(rho.shape == (nx * ny * nz,), f"{where}: density has {rho.shape}")
                expect(u.shape == (nx * ny * nz, 3), f"{where}: velocity has {u.shape}")
                close(float(f["spacing"][0]), fl["agrid"], 1e-15, f"{where}: spacing")
                fluid = b == 0
                expect(
                    int(np.count_nonzero(fluid)) == fl["fluid_nodes"],
                    f"{where}: {np.count_nonzero(fluid)} fluid nodes, summary {fl['fluid_nodes']}",
                )
                check_units(
                    f,
                    {"points": L, "velocity": f"{L}/{T}", "density": f"{M}/{L}^3"},
                    where,
                )
                if i == len(frames) - 1:
                    mass = float(np.sum(rho[fluid])) * fl["agrid"] ** 3
                    close(mass, fl["mass"], 1e-9, f"{where}: fluid mass")
                    vmax = float(np.max(np.linalg.norm(u[fluid], axis=1)))
                    close(vmax, fl["max_velocity"], 1e-9, f"{where}: max fluid speed")
            elif populations is not None:
                members = populations[name]
                expect(f["cells"] == members, f"{where}: cells {f['cells']}, cells.csv {members}")
                nodes = sum(by_name[m]["nodes"] for m in members)
                expect(f["points"].shape == (nodes, 3), f"{where}: {f['points'].shape[0]} points, summary {nodes}")
                ids = f["point_data"]["cell"]
                expect(ids.shape == (nodes,), f"{where}: cell ids {ids.shape}")
                check_units(
                    f,
                    {"points": L, "velocity": f"{L}/{T}", "area": f"{L}^2", "cell": "1"},
                    where,
                )
                if i == len(frames) - 1:
                    for m, part in oif_run.split_cells(f).items():
                        o = by_name[m]
                        expect(part["points"].shape == (o["nodes"], 3), f"{where}: cell {m} points")
                        expect(part["triangles"].shape == (o["triangles"], 3), f"{where}: cell {m} triangles")
                        areas = oif_run.triangle_areas(part["points"], part["triangles"])
                        close(float(np.sum(areas)), o["area"], 1e-12, f"{where}: cell {m} area")
                        vol = oif_run.enclosed_volume(part["points"], part["triangles"])
                        close(vol, o["volume"], 1e-9, f"{where}: cell {m} volume")
            else:
                o = objects[name]
                x, tris = f["points"], f["triangles"]
                expect(x.shape == (o["nodes"], 3), f"{where}: {x.shape[0]} points, summary {o['nodes']}")
                expect(
                    tris.shape == (o["triangles"], 3),
                    f"{where}: {tris.shape[0]} triangles, summary {o['triangles']}",
                )
                expect(int(tris.max()) < o["nodes"], f"{where}: connectivity out of range")
                for a in ("force", "velocity"):
                    expect(f["point_data"][a].shape == (o["nodes"], 3), f"{where}: {a}")
                areas = oif_run.triangle_areas(x, tris)
                close(float(np.sum(f["cell_data"]["area"])), float(np.sum(areas)), 1e-12, f"{where}: area array")
                check_units(
                    f,
                    {"points": L, "velocity": f"{L}/{T}", "area": f"{L}^2", "quality": "1"},
                    where,
                )
                if i == len(frames) - 1:
                    close(float(np.sum(areas)), o["area"], 1e-12, f"{where}: object area")
                    vol = oif_run.enclosed_volume(x, tris)
                    close(vol, o["volume"], 1e-9, f"{where}: object volume")
    # series.csv: every column has a unit, the last row is the summary's state.
    series, su = run.series, run.series_units
    expect(set(series) == set(su), "series.units.json does not list exactly the series' columns")
    expect(su["time"] == T, "series time unit")
    expect(int(series["step"][-1]) == s["steps"], "series' last step")
    close(float(series["time"][-1]), s["time"], 1e-12, "series' last time")
    if run.cells is None:
        for o in s["objects"]:
            close(float(series[f"{o['name']}.area"][-1]), o["area"], 1e-12, f"series {o['name']}.area")
            expect(su[f"{o['name']}.area"] == f"{L}^2", "series area unit")
    else:
        # cells.csv: every column has a unit, the last record holds every object at the end.
        c, cu = run.cells, run.cells_units
        expect(cu is not None and set(c) == set(cu), "cells.units.json does not list exactly the cells' columns")
        expect(cu["area"] == f"{L}^2" and cu["time"] == T, "cells.csv units")
        last = c["step"] == s["steps"]
        expect(sorted(c["cell"][last]) == sorted(by_name), "cells.csv's last record lists every object")
        for name, area in zip(c["cell"][last], c["area"][last]):
            close(float(area), by_name[name]["area"], 1e-12, f"cells.csv {name} area")
    if s["fluid"]:
        close(float(series["fluid.mass"][-1]), s["fluid"]["mass"], 1e-12, "series fluid.mass")
    return files


def main(folders):
    if not folders:
        print("usage: check_runs.py RUN_DIR [RUN_DIR ...]", file=sys.stderr)
        return 2
    for folder in folders:
        try:
            n = check(folder)
        except (Mismatch, KeyError, OSError, ValueError) as e:
            print(f"{folder}: {type(e).__name__}: {e}", file=sys.stderr)
            return 1
        print(f"{folder}: {n} VTK files read and checked")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
