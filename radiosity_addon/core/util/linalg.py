"""Linear algebra the solvers and the transport share."""
import numpy as np


def matvec(F, X):
    """F @ X for float32 F and float64 X (P,C), the fast product the iterations use.

    X is split into float32 high and low parts that go through one BLAS call together, so X is
    not rounded to float32; the BLAS still sums in float32 (relative error about 2e-7). Reading F
    dominates the cost, so this costs little more than a plain float32 product. exact_residual()
    measures what a solve really achieved."""
    hi = X.astype(np.float32)
    lo = (X - hi).astype(np.float32)
    Y = F @ np.concatenate([hi, lo], axis=1)
    C = X.shape[1]
    return Y[:, :C].astype(np.float64) + Y[:, C:]
