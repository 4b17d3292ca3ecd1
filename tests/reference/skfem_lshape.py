"""Solves Laplace's equation on the L-shaped domain (-1, 1)² minus the quadrant x, y > 0 with
scikit-fem (P1, meshes read through meshio), Dirichlet data from the exact solution
u = r^(2/3) sin(2(θ - π/2)/3), singular at the re-entrant corner. Prints one JSON list: per
file, the element count and the H1-seminorm error."""
import json, sys, meshio, numpy as np
from skfem import *
from skfem.helpers import dot, grad
from skfem.io.meshio import from_meshio
def exact(x, y):
    r = np.sqrt(x**2 + y**2); th = np.mod(np.arctan2(y, x) - np.pi/2, 2*np.pi)
    return r**(2/3) * np.sin(2*th/3)
def exact_grad(x, y):
    r = np.sqrt(x**2 + y**2) + 1e-300; th = np.mod(np.arctan2(y, x) - np.pi/2, 2*np.pi)
    ur = (2/3) * r**(-1/3) * np.sin(2*th/3); ut = (2/3) * r**(-1/3) * np.cos(2*th/3)
    phi = np.arctan2(y, x)
    return ur*np.cos(phi) - ut*np.sin(phi), ur*np.sin(phi) + ut*np.cos(phi)
@BilinearForm
def lap(u, v, w): return dot(grad(u), grad(v))
@Functional
def h1err(w):
    gx, gy = exact_grad(w.x[0], w.x[1]); g = w['uh'].grad
    return (g[0]-gx)**2 + (g[1]-gy)**2
out=[]
for f in sys.argv[1:]:
    m = from_meshio(meshio.read(f))
    basis = Basis(m, ElementTriP1(), intorder=6)
    A = lap.assemble(basis)
    D = basis.get_dofs().all()
    x = np.zeros(basis.N)
    x[D] = exact(m.p[0, D], m.p[1, D])
    u = solve(*condense(A, np.zeros(basis.N), x=x, D=D))
    e = float(np.sqrt(h1err.assemble(basis, uh=basis.interpolate(u))))
    out.append({"file": f, "elements": int(m.t.shape[1]), "h1": e})
print(json.dumps(out))
