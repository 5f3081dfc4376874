"""A trained policy: stable-baselines3's DDPG, TD3 and SAC with a numpy ``predict`` (``algorithms``), the saved
``model.zip`` read back with its class, and the deployed actor as a numpy forward pass (``actor``).

Imports ``study``'s core only (config, errors); learning and scoring both import it.
"""
