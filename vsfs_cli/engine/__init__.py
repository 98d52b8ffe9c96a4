"""The engine behind `vsfs analyze`, `vsfs batch`, `vsfs check`, `vsfs info`, `vsfs view` and the Python
API (api.py): one log through the stages, each stage a module, in the order they run:

- configure.py: the configuration of a log (the file given or found, ranked against the log's
  metadata, the options on top) and its hash;
- inspect.py: what `vsfs info` shows (the channels and their roles), nothing analysed;
- outputs.py: the output plan, checked once before the (long) analysis: the formats, --out writable,
  no log overwritten;
- read.py: the log checked, then read and hashed at once;
- compute.py: align, estimate, detect: a `Computed`, in memory;
- write.py: the plan's files, the summary and the run record, all or nothing;
- record.py: the run record read back: fresh outputs (`vsfs view`, `vsfs batch`), the files a run
  would replace.

`run.run_log` is `vsfs analyze` (and each log of a batch): plan, read, compute, write, each once.
Raises only VsfsError subclasses for problems it can explain (ConfigError, InputError); the CLI turns
them into exit codes. Readers, aligner and core are imported when first used.
"""
