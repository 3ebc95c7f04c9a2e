"""psph: MPI-parallel weakly compressible SPH coupled with a finite-element wing."""

from psph.kernel_cache import use_versioned_cache

__version__ = "0.1.0"

use_versioned_cache()  # before any kernel is compiled: a cached kernel must match all the source it inlines
