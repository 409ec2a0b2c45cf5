"""massgame application layer: the command line (and, later, the designer and the REST API)."""
