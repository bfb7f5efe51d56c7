"""A joint Gaussian prior over several variables: the marginal a closed window leaves behind.

With the mean ``mu`` (a ``gtsam.Values``) and the joint information matrix
``Lambda = R^T R`` over the tangent spaces of the variables ``x_1 .. x_n``
(in that order)::

    e(x) = R [Local(mu_1, x_1); ...; Local(mu_n, x_n)]         (whitened, unit noise)
    D e / D x_i = R[:, block i] D Local(mu_i, x_i) / D x_i

``Local`` is each type's ``localCoordinates`` (``Pose3``, ``Rot3``: ``Logmap(mu^-1 x)``,
whose derivative with respect to the retraction of ``x`` is ``LogmapDerivative``
of the result; vectors and IMU biases: the difference, identity).
At ``x = mu`` it is the Gaussian ``N(mu, Lambda^-1)`` in tangent space.

A CustomFactor: GTSAM's ``LinearContainerFactor`` needs a linear factor over
all the keys, and Python can only build those over at most three keys. One
such factor per window costs one Python callback per relinearisation.
"""

from __future__ import annotations

from collections.abc import Sequence

import gtsam
import numpy as np
from numpy.typing import NDArray

from factors.keys import VariableKind, variable_dimension, variable_kind

FloatArray = NDArray[np.float64]


def _local(mean: gtsam.Values, values: gtsam.Values, key: int) -> tuple[FloatArray, FloatArray]:
    """``Local(mean_key, x_key)`` and its derivative with respect to ``x_key``'s retraction."""
    kind = variable_kind(key)
    if kind is VariableKind.POSE:
        jacobian = np.zeros((6, 6), order="F")
        delta = mean.atPose3(key).localCoordinates(values.atPose3(key), None, jacobian)
        return np.asarray(delta), jacobian
    if kind is VariableKind.ROTATION:
        delta = mean.atRot3(key).localCoordinates(values.atRot3(key))
        return np.asarray(delta), np.asarray(gtsam.Rot3.LogmapDerivative(delta))
    if kind is VariableKind.BIAS:
        delta = mean.atConstantBias(key).localCoordinates(values.atConstantBias(key))
        return np.asarray(delta), np.eye(6)
    if kind is VariableKind.POINT:
        delta = values.atPoint3(key) - mean.atPoint3(key)
        return np.asarray(delta), np.eye(3)
    delta = values.atVector(key) - mean.atVector(key)
    return np.asarray(delta), np.eye(delta.size)


def joint_gaussian_prior(
    keys: Sequence[int], mean: gtsam.Values, information: FloatArray
) -> gtsam.CustomFactor:
    """The prior ``N(mean, information^-1)`` on ``keys`` (tangent spaces in key order).

    Variable types and dimensions follow the keys' symbols
    (:func:`factors.keys.variable_kind`, :func:`factors.keys.variable_dimension`).
    """
    key_list = list(keys)
    info = np.asarray(information, dtype=np.float64)
    symmetric = 0.5 * (info + info.T)
    R = np.linalg.cholesky(symmetric).T  # information = R^T R, R upper triangular
    dims = [variable_dimension(key) for key in key_list]
    if sum(dims) != R.shape[0]:
        raise ValueError(f"information is {R.shape[0]}-dimensional, the keys have {sum(dims)}")
    offsets = np.concatenate([[0], np.cumsum(dims)]).astype(int)
    blocks = [R[:, offsets[i] : offsets[i + 1]] for i in range(len(key_list))]
    centre = gtsam.Values()
    centre.insert(mean)

    def error(
        _: gtsam.CustomFactor, values: gtsam.Values, H: gtsam.JacobianVector | None
    ) -> FloatArray:
        deltas = []
        for i, key in enumerate(key_list):
            delta, D_local = _local(centre, values, key)
            deltas.append(delta)
            if H is not None:
                H[i] = blocks[i] @ D_local
        result: FloatArray = np.asarray(R @ np.concatenate(deltas), dtype=np.float64)
        return result

    return gtsam.CustomFactor(gtsam.noiseModel.Unit.Create(R.shape[0]), key_list, error)
