"""What a program is: parameters, groups with their formations, graphs and desired paths (the lowest layer)."""
