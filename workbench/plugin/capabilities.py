"""Optional capabilities: what the core reads from a component beyond its base class.

Each capability is a runtime-checkable Protocol; the core asks ``isinstance(obj, Capability)``
and reads nothing that a capability does not declare. A third-party component gets every
result the built-in ones get by implementing the same capability.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, runtime_checkable

from workbench.geometry.boundary import PiecewiseTraction  # noqa: F401  (declared with the boundary rules)

if TYPE_CHECKING:
    import numpy as np

    from workbench.grains.coarse_grain import Kernel
    from workbench.grains.network import ContactNetwork


@runtime_checkable
class GrainFabric(Protocol):
    """A fabric field estimated from a packing's contact network with a smoothing kernel.

    The run reports the network, the §7 validity ratios and the Coulomb check for such a
    fabric, builds a packing's domain from its network, and coarse-grains the grains' stress
    with its kernel for the comparison with the continuum (docs/theory.md §3, §7-§9).
    """

    #: the contact network the fabric was measured on
    network: ContactNetwork
    #: the kernel of the coarse-graining (its width is the coarse-graining scale)
    kernel: Kernel
    #: grains per averaging neighbourhood, M = φ_n A_eff (docs/theory.md §3)
    M: float

    def normal_fabric(self, points: np.ndarray) -> np.ndarray:
        """Coarse-grained contact-normal fabric G = <n n> (N, 2, 2) at points."""
        ...


@runtime_checkable
class AveragingEstimator(Protocol):
    """A fabric estimator whose averaging size M can be chosen (an M sweep re-estimates)."""

    def params_for_M(self, params: Any, M: float) -> Any:
        """The estimator's parameters with the averaging size set to M (grains)."""
        ...


@runtime_checkable
class FileSource(Protocol):
    """A packing source whose parameters name files (checked to exist before a run)."""

    #: the parameter naming the main file
    file_key: ClassVar[str]
    #: the parameter naming a separate contacts file, or None
    contacts_key: ClassVar[str | None]


@runtime_checkable
class FileImporter(FileSource, Protocol):
    """A packing source that recognises its format from a file's content, so that
    ``source = "auto"`` can choose it."""

    #: True for catch-all formats, used by ``auto`` only when no specific importer says yes
    generic: ClassVar[bool]

    @classmethod
    def can_open(cls, path: Path) -> bool:
        """True when the file's content is of this importer's format (sniffing, no parse)."""
        ...


@runtime_checkable
class SizedBackend(Protocol):
    """A backend that can say how many unknowns a solve will have before it allocates any
    (validation refuses a solve beyond the case's limit or the machine's memory)."""

    def estimate_unknowns(self, domain: Any, params: Any) -> int:
        ...


@runtime_checkable
class SizedSource(Protocol):
    """A packing source that can say how many grains it will make before making them."""

    def estimate_grains(self, params: Any) -> int:
        ...
