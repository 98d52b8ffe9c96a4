"""Fast paths of the readers: fixed-layout CDR decoded with numpy, MCAP chunks and bag records read
directly. Each one declines (returns None or raises its Declined/NotFastDecodable) for anything it does not
handle, and the generic reader takes over (docs/ARCHITECTURE.md, "Fast paths")."""
