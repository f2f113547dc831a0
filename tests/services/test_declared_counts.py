"""Readers refuse files whose headers declare more than their data holds, before allocating it
(issue 14: a 246-byte PLY claiming 2·10⁹ vertices was a MemoryError), and path and scan fields
that cannot be stored (a strip of 1e300 or NaN, 0 joints, a 200,000-character CSV field)."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from libcal.blade import aviation_blade
from services.io._errors import DocumentError
from services.io.blade_files import (
    PATH_COLUMNS,
    read_blade_scan,
    read_mesh,
    read_path,
    write_blade_scan,
    write_mesh,
)
from services.io.pointclouds import read_cloud, write_cloud

#: The header of the attack's file, written here by hand from the PLY format (not by a writer).
_PLY_2E9 = (
    b"ply\nformat binary_little_endian 1.0\nelement vertex 2000000000\nproperty float x\n"
    b"property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
    b"end_header\n"
)


def _attack_ply(tmp_path: Path, name: str) -> Path:
    path = tmp_path / name
    path.write_bytes(_PLY_2E9 + b"\0" * (246 - len(_PLY_2E9)))
    assert path.stat().st_size == 246
    return path


def test_ply_mesh_claiming_2e9_vertices_is_refused_naming_the_element(tmp_path: Path) -> None:
    data = 246 - len(_PLY_2E9)  # 2·10⁹ vertices of three 4-byte floats: 24·10⁹ bytes
    expected = rf"element vertex 2000000000: .*24000000000 bytes.*holds {data}$"
    with pytest.raises(DocumentError, match=expected):
        read_mesh(_attack_ply(tmp_path, "blade.ply"))


def test_ply_cloud_claiming_2e9_vertices_is_refused_naming_the_element(tmp_path: Path) -> None:
    with pytest.raises(DocumentError, match=r"the header declares 2000000000 points"):
        read_cloud(_attack_ply(tmp_path, "cloud.ply"))


def test_ascii_ply_faces_past_the_data_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "m.ply"
    header = (
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 10000000\nproperty list uchar int vertex_indices\nend_header\n"
    )
    path.write_text(header + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    with pytest.raises(DocumentError, match=r"element face 10000000: "):
        read_mesh(path)


def test_pcd_points_past_the_data_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "c.pcd"
    header = (
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1000000000\n"
        "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1000000000\nDATA binary_compressed\n"
    )
    path.write_bytes(header.encode() + struct.pack("<II", 8, 12_000_000_000 % 2**32) + b"\0" * 8)
    with pytest.raises(DocumentError, match=r"POINTS 1000000000: the header declares"):
        read_cloud(path)


def test_binary_stl_triangle_count_past_the_data_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "m.stl"
    path.write_bytes(b"\0" * 80 + struct.pack("<I", 4_000_000_000) + b"\0" * 50)
    with pytest.raises(DocumentError, match=r"triangle count: .*4000000000 triangles"):
        read_mesh(path)


@pytest.mark.parametrize("suffix", [".ply", ".stl"])
def test_honest_meshes_still_read(tmp_path: Path, suffix: str) -> None:
    mesh = aviation_blade(n_span=8, n_chord=6).mesh
    write_mesh(tmp_path / f"m{suffix}", mesh)
    assert len(read_mesh(tmp_path / f"m{suffix}").faces) == len(mesh.faces)


def test_honest_ply_cloud_still_reads(tmp_path: Path) -> None:
    points = np.random.default_rng(0).normal(size=(50, 3))
    write_cloud(tmp_path / "c.ply", points)
    assert np.allclose(read_cloud(tmp_path / "c.ply"), points)


def _path_csv(tmp_path: Path, strip: str) -> Path:
    path = tmp_path / "p.csv"
    row = ["0", "0", "0", "0", "0", "1", "1", "0", "0", "20", strip, "1"]
    path.write_text(",".join(PATH_COLUMNS) + "\n" + ",".join(row) + "\n")
    return path


@pytest.mark.parametrize("strip", ["1e300", "nan", "inf", "2.5", "-3000000000"])
def test_path_strip_that_is_no_int32_is_refused_naming_the_column(tmp_path: Path, strip: str) -> None:
    with pytest.raises(DocumentError, match=r"waypoint 0: strip is .*expected an integer within"):
        read_path(_path_csv(tmp_path, strip))


def test_path_csv_field_of_200000_characters_is_a_document_error(tmp_path: Path) -> None:
    path = tmp_path / "p.csv"
    path.write_text(",".join(PATH_COLUMNS) + "\n" + '"' + "1" * 200_000 + '"' + ",0" * 11 + "\n")
    with pytest.raises(DocumentError, match=r"line \d+: field larger than field limit"):
        read_path(path)


def test_blade_scan_with_zero_joints_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "s.npz"
    write_blade_scan(path, np.zeros((4, 3)), np.zeros(4, dtype=np.int64), np.zeros((2, 0)))
    expected = r"q: expected joint readings \(K, n\) rad, K, n ≥ 1, got shape \(2, 0\)"
    with pytest.raises(DocumentError, match=expected):
        read_blade_scan(path)
