"""Readers of human-motion recordings; :func:`tfs_kin.motion.load` picks one by content and extension."""
