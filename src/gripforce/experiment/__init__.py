"""The pull experiment: the procedure, the campaign grid, resumable recording."""
