"""The ``ca-biped`` command: one module per command."""
