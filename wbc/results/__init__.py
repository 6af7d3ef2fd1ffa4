"""Results folders: paths and atomic writes, the one reader, summary tables, thresholds, the scoreboard, curation, provenance and code identity."""
