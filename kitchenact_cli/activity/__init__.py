"""The activity model: recipes, the per-frame and per-episode scores, rescoring, tuning and the Breakfast Actions importer."""
