"""Contact force chains as VTK polydata (ParaView), like the paper's Figures 10-11.

YADE 2023.02a's ``VTKRecorder(recorders=['intr'])`` crashes (segmentation
fault) on the bed, so the force chains are written here: one line cell per
contact between the two particles' centres, with the normal and shear force
magnitudes (N, in the model's slice) as cell data. Legacy ASCII ``.vtk`` files,
written whole then renamed. Pure Python: :func:`contact_lines` gathers the
contacts under yade, :func:`write_force_chains` only needs the numbers.
"""
import os


def write_force_chains(path, lines):
    """Write contacts as a VTK polydata file.

    Parameters
    ----------
    path : str
        Output file (``.vtk``).
    lines : sequence of (p1, p2, normal_N, shear_N)
        End points (x, y, z in m) and force magnitudes (N) of each contact.
    """
    lines = list(lines)
    tmp = f"{path}.tmp"
    with open(tmp, "w") as out:
        out.write("# vtk DataFile Version 3.0\ncontact force chains (N)\nASCII\nDATASET POLYDATA\n")
        out.write(f"POINTS {2 * len(lines)} double\n")
        for p1, p2, _, _ in lines:
            out.write(f"{p1[0]:.6g} {p1[1]:.6g} {p1[2]:.6g}\n{p2[0]:.6g} {p2[1]:.6g} {p2[2]:.6g}\n")
        out.write(f"LINES {len(lines)} {3 * len(lines)}\n")
        for k in range(len(lines)):
            out.write(f"2 {2 * k} {2 * k + 1}\n")
        out.write(f"CELL_DATA {len(lines)}\n")
        for name, column in (("normal_force_N", 2), ("shear_force_N", 3)):
            out.write(f"SCALARS {name} double 1\nLOOKUP_TABLE default\n")
            out.write("".join(f"{line[column]:.6g}\n" for line in lines))
    os.replace(tmp, path)


def contact_lines(O):
    """(p1, p2, |Fn|, |Fs|) of every real contact of the scene ``O`` (run under yade).

    The end points are the centres of the two contacting bodies (for a box
    wall, the contact point).
    """
    out = []
    for i in O.interactions:
        if not i.isReal:
            continue
        b1, b2 = O.bodies[i.id1], O.bodies[i.id2]
        ends = []
        for b in (b1, b2):
            if b.shape.__class__.__name__ == "Sphere":
                ends.append(tuple(b.state.pos))
            else:
                ends.append(tuple(i.geom.contactPoint))
        out.append((ends[0], ends[1], i.phys.normalForce.norm(), i.phys.shearForce.norm()))
    return out
