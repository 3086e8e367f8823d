"""An L-bracket with holes and a fillet, tessellated from an OpenCASCADE solid as a CAD
export would be: `python scripts/make_bracket.py fixtures/bracket_holes_fillet.stl` (needs the
gmsh Python module, which the test venv has: target/test-venv/bin/python)."""
import sys
import gmsh

out = sys.argv[1] if len(sys.argv) > 1 else "bracket_holes_fillet.stl"
gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
gmsh.model.add("bracket")
occ = gmsh.model.occ
# Base 80 x 50 x 10 and an upright 80 x 10 x 50 on its back edge.
base = occ.addBox(0, 0, 0, 80, 50, 10)
wall = occ.addBox(0, 40, 0, 80, 10, 50)
body = occ.fuse([(3, base)], [(3, wall)])[0][0]
occ.synchronize()
# Fillet the re-entrant edge where the base's top meets the upright's front (y = 40, z = 10).
edge = [e for (d, e) in gmsh.model.getEntities(1)
        if all(abs(a - b) < 1e-6 for a, b in zip(gmsh.model.getBoundingBox(1, e), (0, 40, 10, 80, 40, 10)))]
body = occ.fillet([body[1]], edge, [8.0])[0][1]
# Two through holes in the base (diameter 10), two in the upright (diameter 10), one small one
# in the base (diameter 5) and a counterbore (diameter 16, depth 4) on the first base hole.
tools = [
    occ.addCylinder(20, 20, -1, 0, 0, 12, 5.0),
    occ.addCylinder(60, 20, -1, 0, 0, 12, 5.0),
    occ.addCylinder(40, 12, -1, 0, 0, 12, 2.5),
    occ.addCylinder(20, 20, 6, 0, 0, 5, 8.0),
    occ.addCylinder(25, 39, 32, 0, 12, 0, 5.0),
    occ.addCylinder(55, 39, 32, 0, 12, 0, 5.0),
]
occ.cut([(3, body)], [(3, t) for t in tools])
occ.synchronize()
gmsh.option.setNumber("Mesh.MeshSizeMax", 8.0)
gmsh.option.setNumber("Mesh.MeshSizeMin", 1.0)
gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 16)
gmsh.model.mesh.generate(2)
gmsh.option.setNumber("Mesh.Binary", 1)
gmsh.option.setNumber("Mesh.StlOneSolidPerSurface", 0)
gmsh.write(out)
gmsh.finalize()
