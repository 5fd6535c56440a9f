"""Writing VTK XML PolyData (``.vtp``): what ParaView and ``pyvista.read`` open.

Our own writer, numpy only: the format is an XML header describing every array and
an ``AppendedData`` section holding them as raw little-endian bytes, each preceded by
its byte count as a ``UInt64`` (``header_type="UInt64"``). Cells are given in VTK's
own layout, a flat ``connectivity`` array and the ``offsets`` where each cell ends,
so a mesh of any size is written without a Python loop over its cells. Cell data
runs over the lines first, then the triangles (VTK's order of cell kinds).

The file is written under a temporary name and renamed when complete
(:func:`voroskel.mesh.write.atomic_write`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from xml.sax.saxutils import quoteattr

import numpy as np

from voroskel.errors import InputError
from voroskel.mesh.write import atomic_write

#: VTK's name of each numpy type written, by kind and size (bool is written as
#: ``UInt8``, other integers as ``Int64``, other floats as ``Float64``).
_VTK_TYPES = {("f", 8): "Float64", ("f", 4): "Float32", ("i", 8): "Int64",
              ("i", 4): "Int32", ("u", 1): "UInt8"}

#: Cells in VTK's layout: the vertex indices of every cell one after the other, and
#: the end of each cell in that array (no leading 0, as VTK's XML writer stores them).
Cells = tuple[np.ndarray, np.ndarray]


def triangle_cells(F: np.ndarray) -> Cells:
    """Triangles (m, 3) as VTK cells."""
    F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
    return F.ravel(), np.arange(1, len(F) + 1, dtype=np.int64) * 3


def edge_cells(edges: np.ndarray) -> Cells:
    """Edges (k, 2) as VTK line cells of two points."""
    E = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    return E.ravel(), np.arange(1, len(E) + 1, dtype=np.int64) * 2


def polyline_cells(polylines: Sequence[np.ndarray]) -> Cells:
    """Polylines (each an index array) as VTK polyline cells over the same indices."""
    if not len(polylines):
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    lengths = np.fromiter(map(len, polylines), dtype=np.int64, count=len(polylines))
    return np.concatenate(polylines).astype(np.int64), np.cumsum(lengths)


def _array(name: str, values: np.ndarray, n: int, where: str) -> np.ndarray:
    """``values`` as a contiguous little-endian array VTK can read, checked to be of
    ``n`` tuples."""
    a = np.asarray(values)
    key = (a.dtype.kind, a.dtype.itemsize)
    if a.dtype == bool:
        a = a.astype(np.uint8)
    elif a.dtype.kind in "iu" and key not in _VTK_TYPES:
        a = a.astype(np.int64)
    elif a.dtype.kind == "f" and key not in _VTK_TYPES:
        a = a.astype(np.float64)
    elif key not in _VTK_TYPES:
        raise InputError(f"VTP {where} {name}: cannot write dtype {a.dtype}")
    if a.ndim not in (1, 2) or len(a) != n:
        raise InputError(f"VTP {where} {name}: expected {n} values, got shape {a.shape}")
    return np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<"))


def _check_cells(cells: Cells | None, n_points: int, kind: str) -> Cells:
    """Cells as int64 arrays, their indices checked against ``n_points``."""
    if cells is None:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    conn = np.asarray(cells[0], dtype=np.int64).ravel()
    ends = np.asarray(cells[1], dtype=np.int64).ravel()
    if len(ends) and (ends[-1] != len(conn) or (np.diff(ends, prepend=0) < 1).any()):
        raise InputError(f"VTP {kind}: offsets do not end each cell in the connectivity")
    if len(conn) and (conn.min() < 0 or conn.max() >= n_points):
        raise InputError(f"VTP {kind}: a vertex index is outside the {n_points} points")
    return conn, ends


def write_vtp(
    path: str | os.PathLike[str],
    points: np.ndarray,
    polys: Cells | None = None,
    lines: Cells | None = None,
    point_data: Mapping[str, np.ndarray] | None = None,
    cell_data: Mapping[str, np.ndarray] | None = None,
    normals: str | None = None,
    comment: str = "",
) -> None:
    """Write a VTK XML PolyData file (binary, appended raw data).

    Parameters
    ----------
    path : path-like
    points : (n, 3) float array
    polys : Cells, optional
        Polygon cells (see :func:`triangle_cells`).
    lines : Cells, optional
        Line and polyline cells (see :func:`edge_cells`, :func:`polyline_cells`).
    point_data : mapping of name to (n,) or (n, c) array, optional
        NaN is kept (ParaView draws it in its NaN colour and leaves it out of the
        colour range).
    cell_data : mapping of name to array, optional
        One value (or row) per cell: the lines first, then the polygons.
    normals : str, optional
        The point array to mark as the normals (ParaView shades with it).
    comment : str
        Written as an XML comment after the declaration.

    Raises
    ------
    InputError
        If the points are not finite, an index is outside them, or an array does not
        have one value per point / cell.
    """
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if not np.isfinite(P).all():
        raise InputError(f"{path}: refusing to write non-finite point coordinates")
    n = len(P)
    line_conn, line_ends = _check_cells(lines, n, "lines")
    poly_conn, poly_ends = _check_cells(polys, n, "polys")
    n_cells = len(line_ends) + len(poly_ends)
    blocks: list[np.ndarray] = []
    offset = 0

    def data_array(name: str, a: np.ndarray) -> str:
        """The ``DataArray`` tag of ``a``; its bytes go to the appended section."""
        nonlocal offset
        comps = 1 if a.ndim == 1 else a.shape[1]
        tag = (f'<DataArray type="{_VTK_TYPES[a.dtype.kind, a.dtype.itemsize]}" '
               f'Name={quoteattr(name)} NumberOfComponents="{comps}" format="appended" '
               f'offset="{offset}"/>')
        blocks.append(a)
        offset += 8 + a.nbytes  # the UInt64 byte count, then the data
        return tag

    def section(tag: str, arrays: Mapping[str, np.ndarray], counts: Mapping[str, int],
                attrs: str = "") -> str:
        """An XML element of ``DataArray`` tags, one per array (of ``counts[name]``)."""
        body = "".join(data_array(k, _array(k, v, counts[k], tag)) for k, v in arrays.items())
        return f"<{tag}{attrs}>{body}</{tag}>"

    pdata, cdata = dict(point_data or {}), dict(cell_data or {})
    if normals is not None and normals not in pdata:
        raise InputError(f"VTP normals {normals!r}: no such point array")
    # document order is the order of the appended blocks: the offsets follow it
    parts = [
        f'<Piece NumberOfPoints="{n}" NumberOfVerts="0" NumberOfLines="{len(line_ends)}" '
        f'NumberOfStrips="0" NumberOfPolys="{len(poly_ends)}">',
        section("PointData", pdata, dict.fromkeys(pdata, n),
                f" Normals={quoteattr(normals)}" if normals else ""),
        section("CellData", cdata, dict.fromkeys(cdata, n_cells)),
        section("Points", {"Points": P}, {"Points": n}),
    ]
    for tag, conn, ends in (("Lines", line_conn, line_ends), ("Polys", poly_conn, poly_ends)):
        parts.append(section(tag, {"connectivity": conn, "offsets": ends},
                             {"connectivity": len(conn), "offsets": len(ends)}))
    parts.append("</Piece>")
    xml = ('<?xml version="1.0"?>\n'
           + (f"<!-- {comment.replace('--', '- -')} -->\n" if comment else "")
           + '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" '
           'header_type="UInt64">\n<PolyData>\n' + "\n".join(parts)
           + '\n</PolyData>\n<AppendedData encoding="raw">\n_')
    with atomic_write(path) as fh:
        fh.write(xml.encode("utf-8"))
        for a in blocks:
            fh.write(np.uint64(a.nbytes).astype("<u8").tobytes())
            if a.nbytes:  # an empty view cannot be cast to bytes
                fh.write(memoryview(a).cast("B"))
        fh.write(b"\n</AppendedData>\n</VTKFile>\n")
