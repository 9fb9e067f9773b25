"""Tasks of a campaign: one per (point, sample), each with a stable key and its own seed.

Key
---
``<geometry>/<bc>/<s11>,<s22>,<s12>/s<index>``, e.g. ``hexagon-p20/pressure/1,0.5,0/s0003``:

* geometry ``periodic-NXxNY``, ``rectangle-NXxNY`` or ``hexagon-p<P>``;
* each stress component is the shortest ``repr`` of the float with a trailing
  ``.0`` dropped (1.0 → ``1``, 0.25 → ``0.25``, 1e-7 → ``1e-07``);
* the sample index is zero-padded to at least four digits (``s0003``, ``s12345``).

The part before ``/s`` is the *point* (one cell of the campaign grid). The
file of a task is the key with ``/`` replaced by ``__``.

Seed
----
The δ of a task are drawn from ::

    SeedSequence(entropy=spec.seed, spawn_key=(w0, w1, w2, w3, index))

where ``w0 … w3`` are the first 16 bytes of ``SHA-256(geometry.encode("utf-8"))``
read as four big-endian unsigned 32-bit integers and ``index`` is the sample
index; then ``default_rng(seed_sequence).uniform(0, alpha, n)`` as for any
sample (:func:`forcechain.lattice.draw_delta`). The seed therefore depends only
on the campaign seed, the geometry and the sample index — not on scheduling,
worker count, nor on which other tasks exist.

It deliberately does *not* depend on the boundary condition or the load: sample
``s0003`` of ``hexagon-p20`` is the same packing under walls and under
pressure and under every stress of the campaign, so differences between loads
(the paper's biaxial test: several load directions on the same few samples)
are measured on identical packings. Samples of different geometries, and of
different indices, are independent.
"""
from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass

import numpy as np

from .spec import _num, load_spec


def geometry_key(kind: str, dims) -> str:
    """``periodic-40x40``, ``rectangle-30x30``, ``hexagon-p20``, ``fcc-cell-8x8x8``, ``fcc-block-8x8x8``, or
    ``packing-<file stem>-<8 hex digits of SHA-256(path)>``."""
    if kind == "hexagon":
        return f"hexagon-p{int(dims[0])}"
    if kind == "packing":
        path = str(dims[0])
        stem = os.path.splitext(os.path.basename(path))[0]
        return f"packing-{stem}-{hashlib.sha256(path.encode('utf-8')).hexdigest()[:8]}"
    return f"{kind}-{'x'.join(str(int(v)) for v in dims)}"


def stress_key(stress) -> str:
    return ",".join(_num(0.0 if s == 0 else s) for s in stress)


def geometry_words(geometry: str) -> tuple[int, int, int, int]:
    """The four 32-bit words of SHA-256(geometry) used in the spawn key."""
    d = hashlib.sha256(geometry.encode("utf-8")).digest()
    return tuple(int.from_bytes(d[i:i + 4], "big") for i in (0, 4, 8, 12))


def key_to_filename(key: str) -> str:
    """Task key → file stem in the store (``/`` → ``__``)."""
    return key.replace("/", "__")


@dataclass(frozen=True)
class Task:
    """One sample of one point of a campaign (frozen, picklable, sent to a worker).

    Attributes
    ----------
    key : stable task key (module docstring); point : the key without ``/sNNNN``.
    geometry, kind, dims : the sample shape (``dims`` = (NX, NY), (p,), (NX, NY, NZ) or (path,) of a packing).
    bc : boundary condition name; stress : Voigt order, (σ11, σ22, σ12) or six numbers in 3-D.
    sample : index within the point; alpha : δ bound.
    seed_entropy, spawn_key : the task's ``SeedSequence`` (module docstring).
    method, tol, options : passed to :func:`forcechain.solve`.
    campaign : the campaign name (provenance); save_solution : keep the full HDF5.
    packing_options : read_packing's keywords for a packing file.
    """

    key: str
    point: str
    geometry: str
    kind: str
    dims: tuple
    bc: str
    stress: tuple
    sample: int
    alpha: float
    seed_entropy: int
    spawn_key: tuple
    method: str
    tol: float
    options: tuple
    campaign: str
    save_solution: bool = True
    packing_options: tuple = ()
    #: κ of elastic contacts (docs/theory.md, "Elastic contacts"); inf: rigid
    stiffness: float = math.inf

    @property
    def filename(self) -> str:
        return key_to_filename(self.key)

    def seed_sequence(self) -> np.random.SeedSequence:
        return np.random.SeedSequence(self.seed_entropy, spawn_key=self.spawn_key)

    @property
    def n_discs(self) -> int:
        if self.kind == "hexagon":
            p = self.dims[0]
            return 3 * p * (p - 1) + 1
        if self.kind == "packing":
            return 0  # known once the file is read
        n = int(np.prod(self.dims))
        return 4 * n if self.kind.startswith("fcc") else n

    @property
    def size_label(self) -> str:
        """``p20``, ``30x30``, ``8x8x8``, or a packing file's name."""
        if self.kind == "hexagon":
            return f"p{self.dims[0]}"
        if self.kind == "packing":
            return os.path.basename(str(self.dims[0]))
        return "x".join(str(v) for v in self.dims)

    @property
    def size(self) -> float:
        """Linear size in discs: p for a hexagon, √(NX·NY) for a block or a cell (NX when square), the cube root of
        NX·NY·NZ cubic cells in FCC; NaN for a packing file."""
        if self.kind == "hexagon":
            return float(self.dims[0])
        if self.kind == "packing":
            return float("nan")
        if len(set(self.dims)) == 1:
            return float(self.dims[0])
        return float(np.prod(self.dims)) ** (1.0 / len(self.dims))


def expand_tasks(spec) -> list[Task]:
    """Every task of ``spec`` (a CampaignSpec, a dict or a TOML path), in file order, samples innermost."""
    spec = load_spec(spec)
    tasks = []
    for kind, dims, bc, stress in spec.points:
        geometry = geometry_key(kind, dims)
        words = geometry_words(geometry)
        # every stiffness level solves the same samples (the seed does not depend on κ); a rigid point keeps
        # the key it has without stiffness levels
        for kappa in spec.stiffness or (math.inf,):
            point = f"{geometry}/{bc}/{stress_key(stress)}" + (f"/k{_num(kappa)}" if math.isfinite(kappa) else "")
            for i in range(1 if kind == "packing" else spec.samples):  # a packing file is one sample
                tasks.append(Task(
                    key=f"{point}/s{i:04d}", point=point, geometry=geometry, kind=kind, dims=tuple(dims), bc=bc,
                    stress=tuple(stress), sample=i, alpha=spec.alpha, seed_entropy=spec.seed,
                    spawn_key=(*words, i), method=spec.method, tol=spec.tol, options=spec.options,
                    campaign=spec.name, save_solution=spec.save_solutions, packing_options=spec.packing_options,
                    stiffness=kappa))
    return tasks
