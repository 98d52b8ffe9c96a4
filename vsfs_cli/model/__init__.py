"""The shared vocabulary of every stage: RawLog, Signals, Analysis, the parameters, the role tables.

Nothing here knows a file format or imports another vsfs package (docs/ARCHITECTURE.md).
"""
