"""The force-chain writer (lib/vtk_forces.py) without yade: a file ParaView's legacy reader takes."""
from lib import vtk_forces


def test_force_chain_file_has_one_line_cell_per_contact(tmp_path):
    lines = [((0, 0, 0), (1, 0, 0), 10.0, 1.0), ((1, 0, 0), (1, 2, 0), 5.5, 0.0)]
    path = tmp_path / "f.vtk"
    vtk_forces.write_force_chains(str(path), lines)
    text = path.read_text().split("\n")
    assert text[0] == "# vtk DataFile Version 3.0" and "DATASET POLYDATA" in text
    assert "POINTS 4 double" in text and "LINES 2 6" in text and "CELL_DATA 2" in text
    k = text.index("SCALARS normal_force_N double 1")
    assert [float(v) for v in text[k + 2:k + 4]] == [10.0, 5.5]
    assert text[text.index("LINES 2 6") + 2] == "2 2 3"
    assert not (tmp_path / "f.vtk.tmp").exists()
