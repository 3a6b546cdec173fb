"""The semantic map and what follows from it: containment, free space on surfaces, goal poses."""
