"""Southwell iteration (progressive refinement): shoot the largest unshot radiosity first."""
import numpy as np

from ..util.linalg import matvec
from .monitor import Monitor, Stop, check_system


def solve_southwell(F, rho, e, area, x0=None, tol=1e-4, maxiter=None, callback=None, check_every=None):
    """Progressive refinement (Cohen et al. 1988): repeatedly shoot the patch with the most unshot
    power A_i * sum_c U_i. The unshot radiosity U is exactly the residual of the system.

    One iteration = one shot; the callback runs every `check_every` shots (default P/8), which is
    what the progressive preview shows."""
    check_system(F, rho, e)
    P = len(e)
    area = np.asarray(area, dtype=np.float64)
    maxiter = maxiter or 200 * P + 1000
    check_every = check_every or max(1, P // 8)
    mon = Monitor("southwell", tol, maxiter, callback, float(rho.max()))
    if x0 is None:
        B = e.copy()
        U = e.copy()
    else:
        B = np.array(x0, dtype=np.float64)
        U = e - B + rho * matvec(F, B)
    power = (np.abs(U) * area[:, None]).sum(axis=1)
    FT = np.ascontiguousarray(F.T)     # columns of F as rows: a shot reads contiguous memory
    en = np.linalg.norm(e, axis=0)
    live = en > 0
    shots = 0
    try:
        while True:
            if shots % check_every == 0:
                res = float((np.linalg.norm(U, axis=0)[live] / en[live]).max()) if live.any() else 0.0
                if mon.step(shots, res, B) or shots >= maxiter:
                    break
            i = int(np.argmax(power))
            u = U[i].copy()
            U[i] = 0.0
            power[i] = 0.0
            col = FT[i]
            dB = col[:, None] * u[None, :]
            dB *= rho
            B += dB
            U += dB
            power += area * col * (rho @ np.abs(u))
            shots += 1
    except Stop:
        pass
    return B, mon.finish(F, rho, e, B)
