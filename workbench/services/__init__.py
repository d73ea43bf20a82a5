"""Services the stages and the plugins share, documented for plugin authors
(docs/plugins/services.md): the stage cache (:mod:`.cache`), reuse of sparse LU
factorisations (:mod:`.factors`), atomic writes and output folders (:mod:`.outputs`), and
the size, memory and time limits (:mod:`.sizes`). Plugins import from here, never from
:mod:`workbench.run`."""
