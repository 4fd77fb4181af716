"""The studies: one package per study, with its spec, cells and report."""
