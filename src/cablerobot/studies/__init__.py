"""Studies: the paper's path study and handling task, workspace maps (compute apart from plotting)."""
