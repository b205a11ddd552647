"""What a run leaves behind: its results folder, figures and learned-model diagnostics."""
