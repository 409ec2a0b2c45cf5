"""Where robots are and should be: neighbour searches, shapes, the storyboard's sigma(t), z^d(t)."""
