"""Pictures of runs: offscreen videos, the scene they show, the OpenGL back end and the interactive viewer."""
