"""forcechain: exact equilibrium of rigid frictionless disc packings (Ouaguenouni & Roux).

Data flow: :mod:`lattice` (Sample) → :mod:`boundary` (BC as data) →
:mod:`problem` (assemble G, h0, F) → :mod:`solvers` (solve, method=) →
:mod:`certificate` → :mod:`solution` (Solution) → analysis, campaigns, CLI.
"""
from .version import __version__

from . import io  # noqa: F401  (HDF5 files: forcechain.io.write_solution, load_solution)
from .boundary import Periodic, PressureBoundary, RigidWalls, boundary_from_name
from .certificate import Certificate, certify
from .errors import (CertificateError, CornerStrutWarning, ForceChainError, InputError, MarginalLoadWarning,
                     SmallCellWarning, SolverError, UnsustainableLoadError)
from .lattice import Sample, build, draw_delta, fcc_block, fcc_cell, hexagon, load_delta, periodic_cell, rectangle
from .packing import Packing, make_packing
from .packing_io import read_packing, write_packing
from .mechanics import (check_sustainable, direction_forces_from_stress, strain_from_lambdas,
                        stress_from_direction_forces)
from .problem import Problem, assemble
from .solution import Solution
from .solvers import (ExactSettings, FaceSettings, HighsSettings, IPMSettings, PardisoSettings, PathSettings,
                      RepairSettings, SweepSettings, ViscousSettings, available_methods, elastic_methods, solve)
from .solvers.elastic import solve_stiffness_sweep
from .solvers.settings import ElasticSettings
from .solvers.sweep import biaxial_stresses, solve_load_sweep
from .solvers.path import LoadPath, PathEvent, PathInterval, load_path
from .greens import LinearResponse, Response, response


def equilibrium(sample, bc="periodic", stress=(1.0, 1.0, 0.0), method="auto", **options):
    """Assemble and solve in one call: ``equilibrium(hexagon(10, seed=1), "pressure")``."""
    return solve(assemble(sample, bc, stress), method=method, **options)


__all__ = [
    "Sample", "periodic_cell", "rectangle", "hexagon", "fcc_cell", "fcc_block", "build", "draw_delta", "load_delta",
    "Packing", "make_packing", "read_packing", "write_packing",
    "Periodic", "RigidWalls", "PressureBoundary", "boundary_from_name",
    "Problem", "assemble", "solve", "equilibrium", "available_methods", "Solution", "solve_load_sweep", "biaxial_stresses",
    "load_path", "LoadPath", "PathEvent", "PathInterval",
    "Certificate", "certify", "check_sustainable", "direction_forces_from_stress",
    "stress_from_direction_forces", "strain_from_lambdas",
    "ForceChainError", "InputError", "UnsustainableLoadError", "SolverError", "CertificateError",
    "MarginalLoadWarning", "SmallCellWarning", "CornerStrutWarning", "__version__",
    "IPMSettings", "HighsSettings", "ViscousSettings", "ExactSettings", "RepairSettings", "FaceSettings",
    "PardisoSettings", "SweepSettings", "PathSettings", "response", "LinearResponse", "Response", "ElasticSettings",
    "elastic_methods", "solve_stiffness_sweep",
]
