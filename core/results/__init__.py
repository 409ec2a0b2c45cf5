"""What a run leaves: the ``Run`` and its ``Stop``, the record on disk, the per-state measurements."""
