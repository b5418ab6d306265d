"""Code-generation targets: one folder each (config, printer, templates)."""
