"""What a run reports: its metrics and checks (``summary.json``) and its output files."""
