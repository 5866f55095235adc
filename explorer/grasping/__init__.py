"""grasping."""
