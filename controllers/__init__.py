"""Controllers for the leader-follower formation: pure NumPy, no MuJoCo.

Each controller is a small class with ``reset()`` and ``step(...)``; its state
lives in attributes. They can be tested without a physics engine.
"""
