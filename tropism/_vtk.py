"""VTK XML files: a minimal PolyData ``.vtp`` and collection ``.pvd`` writer, and the
UnstructuredGrid ``.vtu`` through meshio.

The ``.vtp`` is binary inline data (base64, UInt64 headers): compact, read by ParaView,
VTK and pyvista, and needs no VTK installation to write. Every file is written
atomically (temporary file then rename), so a killed run never leaves a half-written
file behind.
"""

from __future__ import annotations

import base64
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

__all__ = ["write_vtp_polyline", "write_vtu", "write_pvd", "read_vtk_arrays", "read_pvd",
           "atomic_write_text", "atomic_write_bytes"]

_VTK_TYPES = {
    np.dtype(np.float64): "Float64",
    np.dtype(np.float32): "Float32",
    np.dtype(np.int64): "Int64",
    np.dtype(np.int32): "Int32",
    np.dtype(np.uint8): "UInt8",
}


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def _array(name: str | None, values: np.ndarray, indent: str = "        ",
           tuples: bool = False) -> str:
    """A binary ``DataArray``; ``tuples``: state ``NumberOfTuples`` (field data needs it:
    VTK reads a field array without it as empty)."""
    a = np.ascontiguousarray(values)
    if a.dtype not in _VTK_TYPES:
        a = a.astype(np.float64)
    ncomp = 1 if a.ndim == 1 else int(np.prod(a.shape[1:]))
    raw = a.tobytes()
    payload = base64.b64encode(np.uint64(len(raw)).tobytes() + raw).decode()
    nm = f' Name="{name}"' if name else ""
    nt = f' NumberOfTuples="{a.shape[0]}"' if tuples else ""
    return (f'{indent}<DataArray type="{_VTK_TYPES[a.dtype]}"{nm} '
            f'NumberOfComponents="{ncomp}"{nt} format="binary">{payload}</DataArray>\n')


def _point_data(point_data: Mapping[str, np.ndarray]) -> str:
    out = "      <PointData>\n"
    for name, v in point_data.items():
        out += _array(name, np.asarray(v))
    return out + "      </PointData>\n"


def _header(kind: str) -> str:
    return ('<?xml version="1.0"?>\n'
            f'<VTKFile type="{kind}" version="1.0" byte_order="LittleEndian" '
            'header_type="UInt64">\n')


def write_vtp_polyline(path, points: np.ndarray, point_data: Mapping[str, np.ndarray],
                       field_data: Mapping[str, float] | None = None) -> None:
    """One polyline through ``points`` ``(n, 3)`` with named point data ``(n,)``/``(n, k)``."""
    points = np.asarray(points, dtype=np.float64)
    n = points.shape[0]
    text = _header("PolyData") + "  <PolyData>\n"
    if field_data:
        text += "    <FieldData>\n"
        for k, v in field_data.items():
            text += _array(k, np.atleast_1d(np.asarray(v, dtype=np.float64)), "      ",
                           tuples=True)
        text += "    </FieldData>\n"
    text += f'    <Piece NumberOfPoints="{n}" NumberOfLines="1">\n'
    text += _point_data(point_data)
    text += "      <Points>\n" + _array(None, points) + "      </Points>\n"
    text += "      <Lines>\n"
    text += _array("connectivity", np.arange(n, dtype=np.int64))
    text += _array("offsets", np.array([n], dtype=np.int64))
    text += "      </Lines>\n    </Piece>\n  </PolyData>\n</VTKFile>\n"
    atomic_write_text(path, text)


def write_vtu(path, points: np.ndarray, cells: np.ndarray, cell_type: str,
              point_data: Mapping[str, np.ndarray], field_data: Mapping[str, float] | None = None,
              compact: bool = False) -> None:
    """An unstructured grid of one cell type (meshio's writer, zlib-compressed),
    ``cells`` ``(m, k)`` point indices in VTK's node order, written atomically.

    ``compact``: single precision point data and coordinates and 32-bit indices (for
    large 3D fields written many times). ``field_data``: numbers or short arrays of the
    whole dataset, e.g. ``{"TimeValue": t}`` (the time ParaView and pyvista read).
    """
    import meshio

    fdt = np.float32 if compact else np.float64
    idt = np.int32 if compact else np.int64
    cells = np.asarray(cells, dtype=idt)
    if cell_type == "wedge":
        # meshio orders a wedge as gmsh does (first triangle turned the other way) and
        # permutes it into VTK's order on writing: hand it gmsh's order
        cells = cells[:, [0, 2, 1, 3, 5, 4]]
    mesh = meshio.Mesh(
        np.asarray(points, dtype=fdt),
        [(cell_type, cells)],
        point_data={n: np.asarray(v, dtype=fdt) for n, v in point_data.items()},
    )
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}.vtu")
    meshio.write(tmp, mesh, file_format="vtu", compression="zlib")
    if field_data:
        # meshio's VTU writer leaves field data out: add it as a FieldData block of ASCII
        # arrays (allowed beside compressed binary ones) before the first Piece
        block = "<FieldData>\n"
        for k, v in field_data.items():
            a = np.atleast_1d(np.asarray(v, dtype=np.float64))
            vals = " ".join(f"{x:.17g}" for x in a)
            block += (f'<DataArray type="Float64" Name="{k}" NumberOfTuples="{a.size}" '
                      f'format="ascii">{vals}</DataArray>\n')
        block += "</FieldData>\n"
        text = tmp.read_text()
        tag = "<UnstructuredGrid>\n"
        k = text.index(tag) + len(tag)
        tmp.write_text(text[:k] + block + text[k:])
    os.replace(tmp, path)


def write_pvd(path, entries: list[tuple[float, str]], note: str | None = None) -> None:
    """A ``.pvd`` collection: ``(time, relative file name)`` per entry; ``note`` an XML
    comment saying which times these are."""
    text = '<?xml version="1.0"?>\n'
    if note:
        text += f"<!-- {note.replace('--', '- -')} -->\n"
    text += ('<VTKFile type="Collection" version="1.0" '
             'byte_order="LittleEndian">\n  <Collection>\n')
    for t, name in entries:
        text += f'    <DataSet timestep="{t:.12g}" group="" part="0" file="{name}"/>\n'
    text += "  </Collection>\n</VTKFile>\n"
    atomic_write_text(path, text)


_NP_TYPES = {v: k for k, v in _VTK_TYPES.items()}


def _decode(node) -> np.ndarray:
    raw = base64.b64decode(node.text.strip())
    nbytes = int(np.frombuffer(raw[:8], dtype=np.uint64)[0])
    a = np.frombuffer(raw[8 : 8 + nbytes], dtype=_NP_TYPES[node.get("type")])
    ncomp = int(node.get("NumberOfComponents", "1"))
    return a.reshape(-1, ncomp) if ncomp > 1 else a


def read_vtk_arrays(path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Points ``(n, 3)`` and point data of a ``.vtp`` written by this module, or of any
    ``.vtu`` (read by meshio, compressed or not)."""
    import xml.etree.ElementTree as ET

    if Path(path).suffix == ".vtu":
        import meshio

        mesh = meshio.read(path)
        return mesh.points, dict(mesh.point_data)

    root = ET.parse(path).getroot()
    piece = root.find(".//Piece")
    points = _decode(piece.find("./Points/DataArray"))
    data = {a.get("Name"): _decode(a) for a in piece.findall("./PointData/DataArray")}
    return points, data


def read_pvd(path) -> list[tuple[float, str]]:
    """``(time, file)`` entries of a ``.pvd`` collection."""
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]
