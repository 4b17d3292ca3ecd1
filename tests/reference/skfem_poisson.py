"""Solves -Δu = 4 on each mesh file given (the unit disk, u = 0 on its boundary; exact
u = 1 - r²) with scikit-fem, reading the mesh through meshio: P1 on 3-node triangles, P2 on
6-node ones (isoparametric). Prints one JSON list: per file, the element count and the
L2 error against the exact solution."""
import json
import sys

import meshio
import numpy as np
from skfem import (
    Basis,
    BilinearForm,
    ElementTriP1,
    ElementTriP2,
    Functional,
    LinearForm,
    MeshTri2,
    condense,
    solve,
)
from skfem.helpers import dot, grad
from skfem.io.meshio import from_meshio


@BilinearForm
def laplace(u, v, w):
    return dot(grad(u), grad(v))


@LinearForm
def load(v, w):
    return 4.0 * v


@Functional
def squared_error(w):
    return (w["uh"] - (1.0 - w.x[0] ** 2 - w.x[1] ** 2)) ** 2


out = []
for path in sys.argv[1:]:
    mesh = from_meshio(meshio.read(path))
    quadratic = isinstance(mesh, MeshTri2)
    basis = Basis(mesh, ElementTriP2() if quadratic else ElementTriP1(), intorder=6)
    a, b = laplace.assemble(basis), load.assemble(basis)
    x = solve(*condense(a, b, D=basis.get_dofs().all()))
    l2 = float(np.sqrt(squared_error.assemble(basis, uh=basis.interpolate(x))))
    out.append({"file": path, "quadratic": quadratic, "elements": int(mesh.t.shape[1]), "l2": l2})
print(json.dumps(out))
