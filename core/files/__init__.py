"""Files: the scenario format (schema, load, dump), run folders, and the exporters."""
