"""Align: raw channels onto one time grid (gaps, jitter, duplicates), feet and CoP, the TF tree
(docs/ARCHITECTURE.md)."""
