"""Read an oif run folder (the output of `oif run SCENE --out DIR`) into Python.

One module, no install step besides its dependencies (`requirements.txt` beside it: numpy and
the VTK wheel). Put this folder on `sys.path` (or copy the file) and:

    import oif_run
    run = oif_run.Run("out/default")
    run.summary["objects"][0]["area"]      # summary.json as a dict
    run.series["time"], run.series_units   # series.csv as numpy columns, their units
    run.collections()                      # {"uniform": [(t, path), ...], "fluid": [...]}
    cell = run.frame("uniform")            # the last frame as numpy arrays
    cell["points"], cell["triangles"], cell["point_data"]["velocity"], cell["units"]

A scene of many cells (the `table` layout of `record.cells`) writes one row per cell per record
to `cells.csv` and one collection per population (all copies of a template in one file per
frame, with a `cell` id array and the names in `frame["cells"]`):

    run = oif_run.Run("out/suspension")
    run.cells["cell"], run.cells["centroid_y"], run.cells_units   # None without cells.csv
    one = run.cell_rows("rbc_0001")                                # one cell's rows
    parts = split_cells(run.frame("rbc"))                          # {name: points, triangles}

`read_frame` reads one `.vtp` (points, triangles, point and cell data) or `.vti` (dimensions,
origin, spacing, point data as flat arrays, x fastest) through VTK's own XML readers, so binary
(compressed, appended) and ASCII files read alike.
"""

import csv
import json
import os
import xml.etree.ElementTree as ET

import numpy as np


def load_summary(folder):
    """`summary.json` of a run folder as a dict."""
    with open(os.path.join(folder, "summary.json"), encoding="utf-8") as f:
        return json.load(f)


def load_series(folder):
    """`series.csv` of a run folder as {column: numpy array of float64}, in column order."""
    with open(os.path.join(folder, "series.csv"), newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    data = np.array([[float(x) for x in r] for r in body], dtype=np.float64).reshape(
        len(body), len(header)
    )
    return {name: data[:, i] for i, name in enumerate(header)}


def load_series_units(folder):
    """`series.units.json`: {column: unit}."""
    with open(os.path.join(folder, "series.units.json"), encoding="utf-8") as f:
        return json.load(f)


TEXT_COLUMNS = ("cell", "template")


def load_cells(folder):
    """`cells.csv` of a run folder as {column: numpy array}, in column order: `cell` and
    `template` as arrays of str, every other column as float64. `None` without the file."""
    path = os.path.join(folder, "cells.csv")
    if not os.path.exists(path):
        return None
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    out = {}
    for i, name in enumerate(header):
        column = [r[i] for r in body]
        if name in TEXT_COLUMNS:
            out[name] = np.array(column, dtype=str)
        else:
            out[name] = np.array([float(x) for x in column], dtype=np.float64)
    return out


def split_cells(frame):
    """A population's frame (with the `cell` arrays) split into {name: {"points", "triangles"}},
    each cell's triangles renumbered into its own points."""
    ids = frame["point_data"]["cell"]
    tri_ids = frame["cell_data"]["cell"]
    out = {}
    for k, name in enumerate(frame["cells"]):
        nodes = np.flatnonzero(ids == k)
        first = int(nodes[0]) if len(nodes) else 0
        out[name] = {
            "points": frame["points"][nodes],
            "triangles": frame["triangles"][tri_ids == k] - first,
        }
    return out


def load_collection(pvd):
    """The frames of a `.pvd` collection: [(time, absolute path)], in file order."""
    root = ET.parse(pvd).getroot()
    base = os.path.dirname(os.path.abspath(pvd))
    return [
        (float(d.get("timestep")), os.path.join(base, d.get("file")))
        for d in root.iter("DataSet")
    ]


def _vtk():
    # Imported on first use so that summary and series read without VTK installed.
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXML import vtkXMLImageDataReader, vtkXMLPolyDataReader

    return vtk_to_numpy, vtkXMLImageDataReader, vtkXMLPolyDataReader


def _arrays(data, vtk_to_numpy):
    return {
        data.GetArrayName(i): vtk_to_numpy(data.GetArray(i)).copy()
        for i in range(data.GetNumberOfArrays())
    }


def _strings(field, name):
    a = field.GetAbstractArray(name)
    if a is None:
        return None
    return [a.GetValue(i) for i in range(a.GetNumberOfValues())]


def _units(field):
    """The field data `units` string array (`NAME=UNIT` entries) as {name: unit}."""
    a = field.GetAbstractArray("units")
    if a is None:
        return {}
    pairs = (a.GetValue(i).split("=", 1) for i in range(a.GetNumberOfValues()))
    return {k: v for k, v in pairs}


def read_frame(path):
    """One `.vtp` or `.vti` file as a dict of numpy arrays.

    `.vtp`: points (n, 3), triangles (m, 3), point_data and cell_data {name: array}, units.
    `.vti`: dimensions (nx, ny, nz), origin, spacing, point_data {name: array}, x fastest, units.
    """
    vtk_to_numpy, image_reader, poly_reader = _vtk()
    if path.endswith(".vtp"):
        r = poly_reader()
    elif path.endswith(".vti"):
        r = image_reader()
    else:
        raise ValueError(f"{path}: expected a .vtp or .vti file")
    if not os.path.exists(path):
        raise FileNotFoundError(path)
    r.SetFileName(path)
    r.Update()
    out = r.GetOutput()
    frame = {
        "path": path,
        "point_data": _arrays(out.GetPointData(), vtk_to_numpy),
        "cell_data": _arrays(out.GetCellData(), vtk_to_numpy),
        "units": _units(out.GetFieldData()),
        "cells": _strings(out.GetFieldData(), "cells"),
    }
    if path.endswith(".vtp"):
        frame["points"] = vtk_to_numpy(out.GetPoints().GetData()).copy()
        polys = out.GetPolys()
        offsets = vtk_to_numpy(polys.GetOffsetsArray())
        if np.any(np.diff(offsets) != 3):
            raise ValueError(f"{path}: a polygon that is not a triangle")
        frame["triangles"] = vtk_to_numpy(polys.GetConnectivityArray()).reshape(-1, 3).copy()
    else:
        frame["dimensions"] = tuple(out.GetDimensions())
        frame["origin"] = np.array(out.GetOrigin())
        frame["spacing"] = np.array(out.GetSpacing())
        frame["points"] = None
    return frame


def triangle_areas(points, triangles):
    """Area of every triangle."""
    a, b, c = (points[triangles[:, k]] for k in range(3))
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def enclosed_volume(points, triangles):
    """Signed volume enclosed by outward-oriented triangles, sum of a·(b×c)/6."""
    a, b, c = (points[triangles[:, k]] for k in range(3))
    return float(np.sum(np.einsum("ij,ij->i", a, np.cross(b, c))) / 6.0)


class Run:
    """A run folder: `summary`, `series`, `series_units`, `cells` and `cells_units` (`None`
    without `cells.csv`), and the VTK frames by collection."""

    def __init__(self, folder):
        self.folder = folder
        self.summary = load_summary(folder)
        self.series = load_series(folder)
        units = os.path.join(folder, "series.units.json")
        self.series_units = load_series_units(folder) if os.path.exists(units) else {}
        self.cells = load_cells(folder)
        units = os.path.join(folder, "cells.units.json")
        self.cells_units = None
        if os.path.exists(units):
            with open(units, encoding="utf-8") as f:
                self.cells_units = json.load(f)

    def cell_rows(self, name):
        """The rows of `cells.csv` of the cell `name`, as {column: array}."""
        if self.cells is None:
            raise KeyError(f"{self.folder} has no cells.csv")
        keep = self.cells["cell"] == name
        if not np.any(keep):
            raise KeyError(f"no cell `{name}` in {self.folder}/cells.csv")
        return {k: v[keep] for k, v in self.cells.items()}

    def collections(self):
        """{collection name (the `.pvd` stem): [(time, path)]} of `vtk/`."""
        vtk = os.path.join(self.folder, "vtk")
        if not os.path.isdir(vtk):
            return {}
        return {
            name[: -len(".pvd")]: load_collection(os.path.join(vtk, name))
            for name in sorted(os.listdir(vtk))
            if name.endswith(".pvd")
        }

    def frame(self, collection, index=-1):
        """Frame `index` (default: the last) of `collection`, as `read_frame` gives it, with its
        `time`."""
        t, path = self.collections()[collection][index]
        f = read_frame(path)
        f["time"] = t
        return f
