"""From result records to numbers and pictures: summaries, statistics, plots, reports."""
