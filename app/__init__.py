"""axleload's application layer: the case-file schema, the command line (and, later, the web API)."""
