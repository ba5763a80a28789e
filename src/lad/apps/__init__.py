"""Applications: the ``lad`` command line. Nothing imports this layer."""
