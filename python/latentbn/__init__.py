"""latentbn: Bayesian networks over high-dimensional observation streams, discretised by
sparse variational GP-LVMs (Ek, Song & Kragic). The same library as the `latentbn` command
line, built by maturin from the crate beside this package.
"""

from ._latentbn import GplvmFit, LatentbnError
from .discretiser import GPLVMDiscretiser

__all__ = ["GPLVMDiscretiser", "GplvmFit", "LatentbnError"]
