"""The viser designer: draw formations and paths, preview the controller live, see the flags, export."""
