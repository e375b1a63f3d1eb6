"""The teleoperation page: its static assets live in ``static/``."""
