"""Figures, statistics and the reproduction report (HTML and Markdown)."""
