"""`vsfs batch` and `vsfs check`: tasks, planning, the local pool and Dask, progress, stamps, JUnit
(docs/ARCHITECTURE.md)."""
