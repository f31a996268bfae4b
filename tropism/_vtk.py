"""VTK XML files: minimal PolyData ``.vtp``, UnstructuredGrid ``.vtu`` (zlib-compressed)
and collection ``.pvd`` writers.

The ``.vtp`` is binary inline data (base64, UInt64 headers): compact, read by ParaView,
VTK and pyvista, and needs no VTK installation to write. Every file is written
atomically (temporary file then rename), so a killed run never leaves a half-written
file behind.
"""

from __future__ import annotations

import base64
import contextlib
import os
import zlib
from collections.abc import Mapping
from pathlib import Path

import numpy as np

__all__ = ["write_vtp_polyline", "write_vtu", "write_pvd", "read_vtk_arrays", "read_vtp_frame",
           "read_pvd", "read_vtu", "atomic_write_text", "atomic_write_bytes", "Encoded",
           "encode_cells", "encode_point_data", "exact_text"]

_VTK_TYPES = {
    np.dtype(np.float64): "Float64",
    np.dtype(np.float32): "Float32",
    np.dtype(np.int64): "Int64",
    np.dtype(np.int32): "Int32",
    np.dtype(np.uint8): "UInt8",
}


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = ""):
    """A temporary path beside ``path`` (``.NAME.tmpPID`` + ``suffix``, for a library
    that wants a file extension) to write to: renamed to ``path`` when the block ends,
    removed if it raises, so that a failed write leaves no partial file under the
    name."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}{suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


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


_ZLIB_BLOCK = 32768  # bytes per compressed block, as meshio and VTK write them
# zlib level 1 (meshio and VTK use the default, 6): on the tissue frames' float32 data it
# compresses ~1.4x faster to files ~4 % larger, on the cells ~5x faster to ~7 % smaller
# (measured on fig5's frames); any zlib reader inflates every level alike
_ZLIB_LEVEL = 1
_VTK_CELLS = {"vertex": 1, "line": 3, "triangle": 5, "quad": 9, "tetra": 10,
              "hexahedron": 12, "wedge": 13, "pyramid": 14}


def _zlib_base64(raw: bytes) -> str:
    """``raw`` as a compressed binary ``DataArray``'s text: the base64 UInt32 header
    (blocks, block size, last block's size, compressed sizes), then the base64 blocks.
    (Arrays that recur in every frame are encoded once by their writer: :class:`Encoded`.)"""
    blocks = [zlib.compress(raw[i:i + _ZLIB_BLOCK], _ZLIB_LEVEL)
              for i in range(0, len(raw), _ZLIB_BLOCK)]
    last = len(raw) - (len(blocks) - 1) * _ZLIB_BLOCK
    header = np.array([len(blocks), _ZLIB_BLOCK, last, *map(len, blocks)], dtype=np.uint32)
    return (base64.b64encode(header.tobytes()).decode()
            + base64.b64encode(b"".join(blocks)).decode())


def _zlib_array(name: str, values: np.ndarray) -> str:
    a = np.ascontiguousarray(values)
    comp = f' NumberOfComponents="{a.shape[1]}"' if a.ndim == 2 else ""
    return (f'<DataArray type="{_VTK_TYPES[a.dtype]}" Name="{name}"{comp} format="binary">\n'
            f"{_zlib_base64(a.tobytes())}\n</DataArray>\n")


class Encoded(str):
    """The XML of one or more ``DataArray``s of a ``.vtu``, encoded once for arrays that
    recur in every frame (:func:`encode_cells`, :func:`encode_point_data`); ``count`` is
    the number of cells it describes (cells) or of values (point data)."""

    count: int

    def __new__(cls, text: str, count: int):
        obj = super().__new__(cls, text)
        obj.count = count
        return obj


def _cells_xml(cells: np.ndarray, cell_type: str, idt) -> str:
    n, m = cells.shape
    return (_zlib_array("connectivity", cells.reshape(-1))
            + _zlib_array("offsets", m * np.arange(1, n + 1, dtype=idt))
            + _zlib_array("types", np.full(n, _VTK_CELLS[cell_type], dtype=np.int64)))


def encode_cells(cells: np.ndarray, cell_type: str, compact: bool = False) -> Encoded:
    """``cells`` as :func:`write_vtu` writes them, to pass to it as they are."""
    cells = np.ascontiguousarray(cells, dtype=np.int32 if compact else np.int64)
    return Encoded(_cells_xml(cells, cell_type, cells.dtype), cells.shape[0])


def encode_point_data(name: str, values: np.ndarray, compact: bool = False) -> Encoded:
    """One point-data array as :func:`write_vtu` writes it, to pass to it as it is."""
    a = np.asarray(values, dtype=np.float32 if compact else np.float64)
    return Encoded(_zlib_array(name, a), a.shape[0])


def write_vtu(path, points: np.ndarray, cells: np.ndarray, cell_type: str,
              point_data: Mapping[str, np.ndarray], field_data: Mapping[str, float] | None = None,
              compact: bool = False) -> None:
    """An unstructured grid of one cell type, zlib-compressed binary data (VTK's
    ``vtkZLibDataCompressor``), ``cells`` ``(m, k)`` point indices in VTK's node order,
    written atomically.

    ``compact``: single precision point data and coordinates and 32-bit indices (for
    large 3D fields written many times). ``field_data``: numbers or short arrays of the
    whole dataset, e.g. ``{"TimeValue": t}`` (the time ParaView and pyvista read).
    ``cells`` and point-data values may be :class:`Encoded` (made with the same
    ``compact``): written as they are.

    The layout is the one meshio 5.3 writes (the file read back by meshio, VTK, pyvista):
    UInt32 block headers, blocks of 32 KiB, the field data as ASCII before the piece; the
    blocks are compressed at zlib's level 1 (``_ZLIB_LEVEL``; meshio uses the default, 6).
    Arrays that recur from frame to frame (the cells, the section coordinates) are passed
    :class:`Encoded`, compressed once per run.
    """
    fdt = np.float32 if compact else np.float64
    idt = np.int32 if compact else np.int64
    if isinstance(cells, Encoded):
        n, cells_xml = cells.count, cells
    else:
        cells = np.ascontiguousarray(cells, dtype=idt)
        n, cells_xml = cells.shape[0], _cells_xml(cells, cell_type, idt)
    points = np.ascontiguousarray(points, dtype=fdt)
    out = ['<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="0.1" '
           'byte_order="LittleEndian" compressor="vtkZLibDataCompressor">\n'
           "<!--This file was written by tropism-->\n<UnstructuredGrid>\n"]
    if field_data:
        out.append("<FieldData>\n")
        for k, v in field_data.items():
            a = np.atleast_1d(np.asarray(v, dtype=np.float64))
            vals = " ".join(f"{x:.17g}" for x in a)
            out.append(f'<DataArray type="Float64" Name="{k}" NumberOfTuples="{a.size}" '
                       f'format="ascii">{vals}</DataArray>\n')
        out.append("</FieldData>\n")
    out.append(f'<Piece NumberOfPoints="{len(points)}" NumberOfCells="{n}">\n<Points>\n')
    out.append(_zlib_array("Points", points))
    out.append("</Points>\n<Cells>\n")
    out.append(cells_xml)
    out.append("</Cells>\n")
    if point_data:
        out.append("<PointData>\n")
        for name, v in point_data.items():
            out.append(v if isinstance(v, Encoded) else _zlib_array(name, np.asarray(v, dtype=fdt)))
        out.append("</PointData>\n")
    out.append("</Piece>\n</UnstructuredGrid>\n</VTKFile>\n")
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}.vtu")
    tmp.write_text("".join(out))
    os.replace(tmp, path)


def exact_text(v) -> str:
    """A float as the shortest text that reads back as the same float (``repr``), a whole
    number without ``.0`` (a count reads as an integer): the run folder's CSV rows and
    .pvd times, so that a folder read back holds its run's values exactly (12 significant
    digits lost up to 5e-12 relative)."""
    text = repr(float(v))
    return text[:-2] if text.endswith(".0") else text


def write_pvd(path, entries: list[tuple[float, str]], note: str | None = None) -> None:
    """A ``.pvd`` collection: ``(time, relative file name)`` per entry; ``note`` an XML
    comment saying which times these are."""
    text = '<?xml version="1.0"?>\n'
    if note:
        text += f"<!-- {note.replace('--', '- -')} -->\n"
    text += ('<VTKFile type="Collection" version="1.0" '
             'byte_order="LittleEndian">\n  <Collection>\n')
    for t, name in entries:
        text += (f'    <DataSet timestep="{exact_text(t)}" group="" part="0" '
                 f'file="{name}"/>\n')
    text += "  </Collection>\n</VTKFile>\n"
    atomic_write_text(path, text)


_NP_TYPES = {v: k for k, v in _VTK_TYPES.items()}


def _decode(node) -> np.ndarray:
    raw = base64.b64decode(node.text.strip())
    nbytes = int(np.frombuffer(raw[:8], dtype=np.uint64)[0])
    a = np.frombuffer(raw[8 : 8 + nbytes], dtype=_NP_TYPES[node.get("type")])
    ncomp = int(node.get("NumberOfComponents", "1"))
    return a.reshape(-1, ncomp) if ncomp > 1 else a


def read_vtu(path):
    """A ``.vtu`` (any, compressed or not) as a ``meshio.Mesh``, read by meshio quietly
    (:func:`tissue._meshfile.read_mesh`: meshio's prints silenced, its ``sys.exit`` on a
    damaged file caught).

    Raises
    ------
    tissue.TissueError
        (a ``ValueError``) naming ``path`` as its key: ``cannot be read (why)``.
    """
    from tissue._meshfile import read_mesh

    return read_mesh(path, None)


def read_vtk_arrays(path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Points ``(n, 3)`` and point data of a ``.vtp`` written by this module, or of any
    ``.vtu`` (:func:`read_vtu`)."""
    if Path(path).suffix == ".vtu":
        mesh = read_vtu(path)
        return mesh.points, dict(mesh.point_data)

    points, data, _ = read_vtp_frame(path)
    return points, data


def read_vtp_frame(path) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Points ``(n, 3)``, point data and field data (``TimeValue``) of a ``.vtp`` written
    by this module.

    Raises
    ------
    xml.etree.ElementTree.ParseError, OSError, ValueError, KeyError, AttributeError
        Not such a file (not XML, no piece, an array that does not decode)."""
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    piece = root.find(".//Piece")
    points = _decode(piece.find("./Points/DataArray"))
    data = {a.get("Name"): _decode(a) for a in piece.findall("./PointData/DataArray")}
    field = {a.get("Name"): _decode(a) for a in root.findall(".//FieldData/DataArray")}
    return points, data, field


def read_pvd(path) -> list[tuple[float, str]]:
    """``(time, file)`` entries of a ``.pvd`` collection.

    Raises
    ------
    xml.etree.ElementTree.ParseError
        Not XML.
    ValueError
        A ``DataSet`` without a finite ``timestep`` or without a ``file``.
    OSError
        The file cannot be opened.
    """
    import math
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    entries = []
    for d in root.iter("DataSet"):
        t, f = d.get("timestep"), d.get("file")
        try:
            t = float(t)
        except (TypeError, ValueError):
            t = math.nan
        if not math.isfinite(t) or not f:
            raise ValueError(f"{Path(path).name}: a DataSet without a finite timestep and a "
                             "file")
        entries.append((t, f))
    return entries
