"""Content-addressed uploads shared by scenes and images."""
