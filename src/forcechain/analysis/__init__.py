"""Analyses of the paper (figs. 1–7, section 6 and 7 numbers) as pure functions.

NumPy arrays and pandas DataFrames in, NumPy/pandas and frozen result objects
out, uncertainties included; no plotting (see :mod:`forcechain.plotting`), no
solving (the callers hand in solutions or campaign summaries).

* :mod:`.fits` — weighted lines, plateaus, exponentials, z-scores;
* :mod:`.finite_size` — per-BC size tables and n → ∞ limits (fig. 2, λ/α, k);
* :mod:`.forces` — p(f) with a boundary layer cut, the f ≥ 2 tail fit (figs. 3, 7);
* :mod:`.strain` — λ/α, packing fraction Φ from disc and cell areas, k;
* :mod:`.rve` — stress correlation length, disturbance attenuation, wall depth;
* :mod:`.biaxial` — loads of section 7, envelope φ = 0, asymptotes (figs. 5, 6);
* :mod:`.path` — load paths: the staircase, strain jumps, changes per event, events against size.
"""
from .biaxial import (asymptotes, biaxial_stress, convexity_violations, envelope_curve,
                      tangent_polygon, tangent_segment, wrapping_line_bounds)
from .finite_size import (DEFAULT_METHODS, FiniteSizeResult, Limit, equivalent_p, finite_size_limits,
                          limit_of_table, size_table)
from .fits import (ExponentialFit, LinearFit, Mean, exponential_fit, sample_stats, weighted_linear_fit,
                   weighted_polynomial_intercept,
                   weighted_mean, z_score)
from .forces import (ForceDensity, TailFit, contact_midpoints, density_distance, distance_from_boundary,
                     fit_tail, force_density, paper_tail)
from .path import Staircase, changes_per_event, events_scaling, jump_sizes, log_histogram, staircase
from .rve import (Profile, attenuation_length, chain_correlation, window_rve_size, boundary_depth, correlation_function, correlation_length,
                  disc_stress, integral_length, merge_correlations, periodic_distance, radial_profile,
                  window_variance)
from .strain import PHI0, cell_area, isotropic_strain_ratio, k_from_lambda, packing_fraction, packing_k

__all__ = [
    "Staircase", "staircase", "jump_sizes", "changes_per_event", "log_histogram", "events_scaling",
    "asymptotes", "biaxial_stress", "convexity_violations", "envelope_curve",
    "tangent_polygon", "tangent_segment", "wrapping_line_bounds",
    "DEFAULT_METHODS", "FiniteSizeResult", "Limit", "equivalent_p", "finite_size_limits",
    "limit_of_table", "size_table",
    "ExponentialFit", "LinearFit", "Mean", "exponential_fit", "sample_stats", "weighted_linear_fit",
    "weighted_polynomial_intercept",
    "weighted_mean", "z_score",
    "ForceDensity", "TailFit", "contact_midpoints", "density_distance", "distance_from_boundary", "fit_tail",
    "force_density", "paper_tail",
    "Profile", "attenuation_length", "chain_correlation", "window_rve_size", "boundary_depth", "correlation_function", "correlation_length",
    "disc_stress", "integral_length", "merge_correlations", "periodic_distance", "radial_profile",
    "window_variance",
    "PHI0", "cell_area", "isotropic_strain_ratio", "k_from_lambda", "packing_fraction", "packing_k",
]
