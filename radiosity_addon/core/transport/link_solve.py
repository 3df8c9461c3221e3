"""The hierarchical transport's solve: Jacobi or block Gauss-Seidel sweeps over a LinkTransport's
links, with the links refined between converged solves (transport.hierarchical).

The system is (I - R links pull) B = e: B (P,3) the patches' radiosity (W/m^2), e (P,3) their
emitted plus directly reflected light, rho (P,3) their reflectance; pull(B) (n_nodes,3) the
patches' values followed by each cluster's area-weighted mean (PatchTree.pull), and
rows_times(X, s, u) rows s..u-1 of the links times such node values.

These passes do not go through solvers/jacobi.py and solvers/gauss_seidel.py, because their
floating-point results would change. Those solvers take a dense float32 F (check_system reads
F.shape, util.linalg.matvec splits B into float32 halves for one BLAS product, Monitor.finish
computes exact_residual from rows of F) and start a new Monitor and iteration count per call. The
passes here multiply the links in float64 (float32 values times float64 node values, summed by
reduceat) and keep one Monitor and one iteration budget across refinement rounds. And the
Gauss-Seidel here updates a block's rows together (Jacobi within a block) and then brings the
cluster means up to date, where solvers.gauss_seidel is point Gauss-Seidel (forward substitution
within each block).
"""
import numpy as np

from ..solvers.monitor import Stop, relative


def refined_solve(links, rho, e, mon, maxiter, x0, blocks, refine_passes):
    """B (P,3) from sweeps over `links` (a LinkTransport) from x0 (None: e), and the number of links
    opened. Each time the sweeps converge and fewer than refine_passes rounds have refined the
    links, links.refine(B, rho) opens the links that are too coarse, and the sweeps go on from
    that B with the same Monitor `mon` and iteration count, up to maxiter in all. blocks: the row
    ranges (s, u) of one sweep (one range: Jacobi). The callback stopping the solve (Stop) ends
    it quietly."""
    B = e.copy() if x0 is None else np.array(x0, dtype=np.float64)
    k = 0
    opened = 0
    try:
        while True:
            B, k, done = sweeps(links, rho, e, B, mon, k, maxiter, blocks)
            if not done or links.passes >= refine_passes:
                break
            n_open = links.refine(B, rho)
            opened += n_open
            if n_open == 0:
                break
            mon.info.converged = False
    except Stop:
        pass
    return B, opened


def sweeps(links, rho, e, B, mon, k, maxiter, blocks):
    """Sweeps from B at iteration k until `mon` reports convergence: (B, k, True); or until k
    reaches maxiter: (B, k, False), after one last check on the true residual. Each iteration
    checks the Jacobi update's change (its relative size is the residual), then takes that update
    (one block) or a block Gauss-Seidel sweep (gauss_seidel_sweep)."""
    P = len(links)
    t = links.tree
    while k < maxiter:
        X = t.pull(B)
        Bj = e + rho * links.rows_times(X, 0, P)
        if mon.step(k, relative(Bj - B, e), B):
            return B, k, True
        if len(blocks) == 1:
            B = Bj
        else:
            gauss_seidel_sweep(links, rho, e, B, X, blocks)
        k += 1
    mon.step(k, relative(e - B + rho * links.matvec(B), e), B)
    return B, k, False


def gauss_seidel_sweep(links, rho, e, B, X, blocks):
    """One block Gauss-Seidel sweep, in place on B (P,3) and its pulled values X (n_nodes,3): block
    by block, the block's rows take e + rho * links @ X together, and the clusters' means in X take
    their change at once, so the next blocks see it."""
    t = links.tree
    P = len(links)
    A = t.area[:P]
    for s, u in blocks:
        Bn = e[s:u] + rho[s:u] * links.rows_times(X, s, u)
        dB = Bn - B[s:u]
        B[s:u] = Bn
        X[s:u] = Bn
        for L in range(t.depth_count):        # keep the cluster means current
            a = t.anc[L, s:u]
            inner = a >= P
            if inner.any():
                np.add.at(X, a[inner], (A[s:u][inner] / t.area[a[inner]])[:, None] * dB[inner])
