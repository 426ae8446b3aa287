"""Write the CalculiX decks of the bolted lap-joint beam used by tests/test_fe_calculix.py.

Two steel strips (units mm, N, t, s), 120 x 20 x 5 mm each, overlap by 40 mm:
strip A (nodes 1001..) spans x = 0..120, z = 0..5 and is clamped at x = 0;
strip B (nodes 2001..) spans x = 80..200, z = 5..10. In the overlap the
coincident nodes of A's top and B's bottom face are tied in y and z by stiff
springs (normal contact and lateral hold) and free in x, except at the two
bolts (node pairs at x = 90 and 110, y = 10), where jointdyn puts Jenkins
joints in x. Mesh: C3D8 bricks of 5 x 10 x 2.5 mm.

- lap_mesh.inp: nodes, elements, material, clamp, tie springs;
- lap_free.inp: the mesh, and a last step storing K and M (SOLVER=MATRIXSTORAGE);
- lap_stuck.inp: the mesh plus springs of the joints' stuck stiffness in x at
  the bolts, and a frequency step: CalculiX's own stuck frequencies.

Run from this folder: python make_lap_beam.py
"""

from pathlib import Path

LENGTH, OVERLAP_START, WIDTH, THICKNESS = 120.0, 80.0, 20.0, 5.0
NX, NY, NZ = 24, 2, 2
BOLTS_X = (90.0, 110.0)
BOLT_Y = 10.0
TIE_STIFFNESS = 1.0e7      # N/mm, y and z
JOINT_STIFFNESS = 5.0e4    # N/mm, x (the Jenkins joints' stuck stiffness)


def node_id(strip, ix, iy, iz):
    return (1000 if strip == "A" else 2000) + 1 + ix * (NY + 1) * (NZ + 1) + iz * (NY + 1) + iy


def strip_nodes(strip):
    x0, z0 = (0.0, 0.0) if strip == "A" else (OVERLAP_START, THICKNESS)
    for ix in range(NX + 1):
        for iz in range(NZ + 1):
            for iy in range(NY + 1):
                yield node_id(strip, ix, iy, iz), x0 + ix * LENGTH / NX, iy * WIDTH / NY, z0 + iz * THICKNESS / NZ


def strip_elements(strip, first):
    number = first
    for ix in range(NX):
        for iy in range(NY):
            for iz in range(NZ):
                n = lambda dx, dy, dz: node_id(strip, ix + dx, iy + dy, iz + dz)  # noqa: E731
                yield number, (n(0, 0, 0), n(1, 0, 0), n(1, 1, 0), n(0, 1, 0), n(0, 0, 1), n(1, 0, 1), n(1, 1, 1),
                               n(0, 1, 1))
                number += 1


def interface_pairs():
    """(A top node, B bottom node, x, y) of coincident nodes in the overlap."""
    step = LENGTH / NX
    for ix_b in range(NX + 1):
        x = OVERLAP_START + ix_b * step
        ix_a = round(x / step)
        if ix_a > NX:
            break
        for iy in range(NY + 1):
            yield node_id("A", ix_a, iy, NZ), node_id("B", ix_b, iy, 0), x, iy * WIDTH / NY


def bolt_pairs():
    return [(a, b) for a, b, x, y in interface_pairs() if x in BOLTS_X and y == BOLT_Y]


def mesh_deck() -> str:
    lines = ["** bolted lap-joint beam: mesh, material, clamp and interface ties (make_lap_beam.py)", "*NODE"]
    for strip in "AB":
        lines += [f"{i}, {x:.6g}, {y:.6g}, {z:.6g}" for i, x, y, z in strip_nodes(strip)]
    for strip, first in (("A", 1), ("B", 1001)):
        lines.append(f"*ELEMENT, TYPE=C3D8, ELSET=STRIP{strip}")
        lines += [f"{e}, " + ", ".join(str(n) for n in nodes) for e, nodes in strip_elements(strip, first)]
    lines.append("*ELSET, ELSET=EALL\nSTRIPA, STRIPB")
    number = 5001
    for direction, label in ((2, "TIEY"), (3, "TIEZ")):
        lines.append(f"*ELEMENT, TYPE=SPRING2, ELSET={label}")
        for a, b, _, _ in interface_pairs():
            lines.append(f"{number}, {a}, {b}")
            number += 1
        lines += [f"*SPRING, ELSET={label}", f"{direction}, {direction}", f"{TIE_STIFFNESS:.6e}"]
    lines += ["*NSET, NSET=CLAMP"]
    lines += [f"{i}," for i, x, _, _ in strip_nodes("A") if x == 0.0]
    lines += ["*BOUNDARY", "CLAMP, 1, 3",
              "*MATERIAL, NAME=STEEL", "*ELASTIC", "210000., 0.3", "*DENSITY", "7.85e-9",
              "*SOLID SECTION, ELSET=EALL, MATERIAL=STEEL"]
    return "\n".join(lines) + "\n"


def free_deck() -> str:
    return ("** bolted lap-joint beam without its bolts' x stiffness: store K and M\n"
            "*INCLUDE, INPUT=lap_mesh.inp\n"
            "*STEP\n*FREQUENCY, SOLVER=MATRIXSTORAGE\n1\n*END STEP\n")


def stuck_deck() -> str:
    lines = ["** bolted lap-joint beam with the bolts stuck (springs of the joints' stiffness in x): frequencies",
             "*INCLUDE, INPUT=lap_mesh.inp", "*ELEMENT, TYPE=SPRING2, ELSET=BOLTS"]
    lines += [f"{9001 + k}, {a}, {b}" for k, (a, b) in enumerate(bolt_pairs())]
    lines += ["*SPRING, ELSET=BOLTS", "1, 1", f"{JOINT_STIFFNESS:.6e}",
              "*STEP", "*FREQUENCY", "8", "*END STEP"]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    here = Path(__file__).resolve().parent
    (here / "lap_mesh.inp").write_text(mesh_deck())
    (here / "lap_free.inp").write_text(free_deck())
    (here / "lap_stuck.inp").write_text(stuck_deck())
    print("bolts (A node, B node):", bolt_pairs())
