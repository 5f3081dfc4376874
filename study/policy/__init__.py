"""A trained policy: stable-baselines3's DDPG, TD3 and SAC with a numpy ``predict`` (``algorithms``), the saved
``model.zip`` read back with its class, the deployed actor as a numpy forward pass (``actor``), and that actor
read from a ``model.zip`` without torch or SB3 (``saved``: what ``study evaluate`` needs).

Imports ``study``'s core only (config, errors); learning and scoring both import it.
"""
