"""The field algebra: formulas of x and y from case files (parsed, never evaluated as code),
their numeric and symbolic forms, polynomial fields, size and time limits, and the portable
(picklable) form of a field. The bottom of the core: it imports nothing of the project but
:mod:`workbench.errors`."""
