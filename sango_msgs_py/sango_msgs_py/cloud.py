"""sensor_msgs/PointCloud2 <-> numpy structured arrays (one point per row, height 1)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from .errors import MessageError

_TO_NUMPY = {
    PointField.INT8: "i1",
    PointField.UINT8: "u1",
    PointField.INT16: "i2",
    PointField.UINT16: "u2",
    PointField.INT32: "i4",
    PointField.UINT32: "u4",
    PointField.FLOAT32: "f4",
    PointField.FLOAT64: "f8",
}
_FROM_NUMPY = {v: k for k, v in _TO_NUMPY.items()}


def cloud_dtype(fields: list[tuple[str, str]]) -> np.dtype:
    """A packed little-endian structured dtype from (name, 'f8' | 'i4' | 'u1' ...) pairs."""
    return np.dtype([(n, "<" + t) for n, t in fields])


def to_cloud(rows: NDArray, header: Header) -> PointCloud2:
    """A PointCloud2 (height 1) carrying the structured array ``rows`` byte for byte."""
    dt = rows.dtype
    if dt.names is None or dt.fields is None:
        raise MessageError("point cloud rows must be a structured array")
    fields = []
    for name in dt.names:
        sub, offset = dt.fields[name][:2]
        fields.append(
            PointField(name=name, offset=offset, datatype=_FROM_NUMPY[sub.str[1:]], count=1)
        )
    data = np.ascontiguousarray(rows).astype(dt.newbyteorder("<"), copy=False)
    fields_of = dt.fields
    finite = all(np.isfinite(rows[n]).all() for n in dt.names if fields_of[n][0].kind == "f")
    return PointCloud2(
        header=header,
        height=1,
        width=len(rows),
        fields=fields,
        is_bigendian=False,
        point_step=dt.itemsize,
        row_step=dt.itemsize * len(rows),
        data=data.tobytes(),
        is_dense=bool(finite),
    )


def from_cloud(msg: PointCloud2, required: dict[str, str], what: str) -> NDArray:
    """The rows of a PointCloud2 as a structured array with (at least) the ``required``
    fields, each converted to the given numpy type; MessageError names what is wrong."""
    by_name = {f.name: f for f in msg.fields}
    missing = [n for n in required if n not in by_name]
    if missing:
        raise MessageError(f"{what}: missing fields {missing} (has {sorted(by_name)})")
    n = int(msg.width) * int(msg.height)
    step = int(msg.point_step)
    if n and step <= 0:
        raise MessageError(f"{what}: point_step must be > 0")
    if int(msg.height) > 1 and int(msg.row_step) != step * int(msg.width):
        raise MessageError(f"{what}: row_step {msg.row_step} != point_step * width")
    if len(msg.data) != n * step:
        raise MessageError(
            f"{what}: data has {len(msg.data)} bytes, width*height*point_step is {n * step}"
        )
    order = ">" if msg.is_bigendian else "<"
    names, formats, offsets = [], [], []
    for name in required:
        f = by_name[name]
        if f.datatype not in _TO_NUMPY or f.count != 1:
            raise MessageError(f"{what}: field {name} has datatype {f.datatype}, count {f.count}")
        size = np.dtype(_TO_NUMPY[f.datatype]).itemsize
        if f.offset + size > step:
            raise MessageError(f"{what}: field {name} lies outside point_step {step}")
        names.append(name)
        formats.append(order + _TO_NUMPY[f.datatype])
        offsets.append(f.offset)
    src = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": step})
    raw = np.frombuffer(memoryview(msg.data).cast("B"), dtype=src, count=n) if n else None
    out = np.zeros(n, dtype=cloud_dtype(list(required.items())))
    if raw is not None:
        for name in names:
            out[name] = raw[name]
    return out
