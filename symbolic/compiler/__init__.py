"""The compiler: a robot's symbolic model to fast numeric kernels, cached on disk.

One job a module, imports in one direction (each imports only those above it):

- :mod:`.printer` — SymEngine expressions to straight-line Python (common-subexpression elimination);
- :mod:`.template` — the fixed numba code of every model: forward dynamics (Cholesky) and the integrators;
- :mod:`.template_parametric` — the same entry points with the inertial parameters an argument (the parametric model);
- :mod:`.template_derivatives` — the derivatives of inverse and forward dynamics and of the integrators' step;
- :mod:`.generate` — a robot's derivation printed as kernels around the template;
- :mod:`.cache` — the disk cache: keys, file lock, atomic writes, checksums, importing a generated module;
- :mod:`.model` — :func:`compile_model` and the :class:`CompiledModel` runtime.
"""

from .cache import cache_dir, module_path
from .generate import TEMPLATE_PATH, generate_source
from .model import CompiledModel, KernelSet, compile_model

__all__ = [
    "TEMPLATE_PATH",
    "CompiledModel",
    "KernelSet",
    "cache_dir",
    "compile_model",
    "generate_source",
    "module_path",
]
