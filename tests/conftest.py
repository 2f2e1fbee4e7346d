import os

# Headless by default: rendering tests pick osmesa unless told otherwise.
os.environ.setdefault("MUJOCO_GL", "osmesa")
