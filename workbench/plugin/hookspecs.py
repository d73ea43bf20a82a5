"""The hooks a stressgeo plugin implements (entry-point group ``stressgeo``).

Each hook returns the component classes the plugin adds, of one kind. A plugin module
implements any subset, marking its functions with :data:`hookimpl`; a function so marked
whose name matches no hook below is an error when the plugin loads. The table of kinds in
:mod:`workbench.plugin.registry` names these hooks, one per kind.
"""

from __future__ import annotations

import pluggy

hookspec = pluggy.HookspecMarker("stressgeo")
hookimpl = pluggy.HookimplMarker("stressgeo")


@hookspec
def stressgeo_packing_sources() -> list[type]:
    """Packing sources (subclasses of workbench.PackingSource)."""


@hookspec
def stressgeo_fabric_estimators() -> list[type]:
    """Fabric estimators (subclasses of workbench.FabricEstimator)."""


@hookspec
def stressgeo_backends() -> list[type]:
    """Continuum backends (subclasses of workbench.Backend)."""


@hookspec
def stressgeo_reporters() -> list[type]:
    """Reporters, one output format each (subclasses of workbench.Reporter)."""


@hookspec
def stressgeo_domain_readers() -> list[type]:
    """Domain-file readers, by file ending (subclasses of workbench.DomainReader)."""


@hookspec
def stressgeo_commands() -> list[type]:
    """Subcommands of ``stressgeo`` (subclasses of workbench.Command)."""
