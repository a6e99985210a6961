"""Learning the weight distribution from demonstrations (seed eq. 3), arrays in, arrays out.

Model, per demonstration ``i`` and DoF ``d``: ``y_id = P_i w_id + e``, ``e ~ N(0, sigma_d^2 I)``,
``w_i ~ N(mu, Sigma)`` with ``w = [w_dof0 (K), w_dof1 (K), ...]`` and ``P_i (n_i, K)`` the basis
at the demo's phases. Memory is ``O(n_weights^2 * chunk + n_demos * n_weights)`` plus the data;
no ``(n_steps * n_dofs)^2`` matrix exists.

Modules:

* :mod:`~promp.learning.statistics` -- sufficient statistics, formed from centred data;
* :mod:`~promp.learning.prior` -- :class:`EMPrior`, the validated priors of EM;
* :mod:`~promp.learning.em` -- :func:`fit_em`: E-step (weight or observation space), M-step,
  objective;
* :mod:`~promp.learning.two_stage` -- :func:`fit_two_stage`: ridge regression per
  demonstration, then the sample mean and covariance of the weights (singular when
  ``n_demos <= n_weights``).

Examples
--------
>>> import numpy as np
>>> from promp import GaussianBasis
>>> from promp.learning import demo_statistics, fit_em
>>> z = np.linspace(0, 1, 30)
>>> ys = [np.sin(np.pi * z)[:, None] * a for a in (0.9, 1.0, 1.2)]
>>> res = fit_em(demo_statistics([GaussianBasis(5)(z)], np.zeros(3, int), ys))
>>> res.method, res.converged, res.weight_mean.shape
('em', True, (5,))
"""

from .em import (
    ConvergenceWarning,
    CovFactor,
    EMParams,
    EStep,
    e_step,
    em_iteration_flops,
    em_seconds_estimate,
    fit_em,
    log_prior,
    m_step,
    objective,
    uses_observation_space,
)
from .prior import DEFAULT_PRIOR_SCALE, EMPrior, ResolvedPrior, resolve_prior
from .statistics import DemoStatistics, demo_statistics
from .two_stage import FitResult, fit_two_stage

__all__ = [
    "DEFAULT_PRIOR_SCALE",
    "ConvergenceWarning",
    "CovFactor",
    "DemoStatistics",
    "EMParams",
    "EMPrior",
    "EStep",
    "FitResult",
    "ResolvedPrior",
    "demo_statistics",
    "e_step",
    "em_iteration_flops",
    "em_seconds_estimate",
    "fit_em",
    "fit_two_stage",
    "log_prior",
    "m_step",
    "objective",
    "resolve_prior",
    "uses_observation_space",
]
