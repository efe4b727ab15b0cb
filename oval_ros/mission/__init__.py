"""The main job: the five nodes as processes, a sequence of goals, a report folder."""
