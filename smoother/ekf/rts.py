"""Rauch-Tung-Striebel smoothing over either EKF, in bounded memory.

Backward recursion over the filter epochs (extended RTS, using the forward
pass's linearisation):

    C_k     = P_k|k F_k+1^T P_k+1|k^+
    x_k|N   = x_k|k + C_k (x_k+1|N - x_k+1|k)
    P_k|N   = P_k|k + C_k (P_k+1|N - P_k+1|k) C_k^T

followed by quaternion normalisation as in the filter. ``P_k+1|k`` is singular
in exactly one direction, the radial quaternion direction ``e`` (the filter
keeps the quaternion covariance tangent; see :mod:`smoother.ekf.core`), and
``F_k+1^T e = 0``; its pseudo-inverse is ``(P + e e^T)^-1 - e e^T``, so
``C_k = P_k|k F^T (P_k+1|k + e e^T)^-1`` exactly.

Memory: storing ``P_k|k``, ``P_k+1|k`` and ``F`` for every epoch of a 1 h mission
(~360k IMU epochs, 16-22 states) would take 2-4 GB. The forward pass instead
keeps a checkpoint (state, covariance, held input) every
``checkpoint_interval`` epochs; the backward pass re-runs one segment at a time
from its checkpoint (the filter is deterministic, so the re-run reproduces the
forward pass exactly), keeping that segment's per-epoch quantities only, and
smooths through it. Memory is ``O(interval n^2 + (epochs / interval) n^2)``;
the cost is one extra forward pass.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smoother.ekf import kernels
from smoother.ekf.runner import EkfRunner, ForwardRun, Outputs, write_output_row
from smoother.errors import EstimationError

FloatArray = NDArray[np.float64]


def smooth(runner: EkfRunner, forward: ForwardRun) -> Outputs:
    """Smoothed outputs at the forward pass's output epochs (re-running it segment-wise)."""
    if not forward.checkpoints or forward.checkpoints[0][0] != 0:
        raise EstimationError(
            "the forward pass kept no checkpoints: run it with a checkpoint_interval to smooth"
        )
    layout = runner.layout
    is_output = runner.plan.is_output
    outputs = Outputs.create(forward.outputs.t_ns)
    output_row = int(np.count_nonzero(is_output)) - 1
    bounds = [epoch for epoch, _ in forward.checkpoints] + [forward.epochs]
    x_s: FloatArray | None = None
    P_s: FloatArray | None = None
    x_pred_next = P_pred_next = F_next = np.zeros(0)
    for k in range(len(forward.checkpoints) - 1, -1, -1):
        start, state = forward.checkpoints[k]
        trace = runner.rerun(state, start, bounds[k + 1])
        for i in range(bounds[k + 1] - start - 1, -1, -1):
            if x_s is None or P_s is None:
                x_s, P_s = trace.x_post[i].copy(), trace.P_post[i].copy()
            else:
                try:  # the backward step of the module docstring
                    x_s, P_s = kernels.rts_step(
                        trace.x_post[i],
                        trace.P_post[i],
                        x_pred_next,
                        P_pred_next,
                        F_next,
                        x_s,
                        P_s,
                        layout.q.start,
                    )
                except np.linalg.LinAlgError:
                    raise EstimationError(
                        "RTS: a predicted covariance is singular (a diverged filter)"
                    ) from None
            if is_output[start + i]:
                write_output_row(outputs, output_row, layout, x_s, P_s)
                output_row -= 1
            # views: a trace is not written to after its re-run
            x_pred_next, P_pred_next, F_next = trace.x_pred[i], trace.P_pred[i], trace.F[i]
    return outputs
