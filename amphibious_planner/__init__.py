"""Improved APF + dynamic window motion planning for an amphibious robot fish."""

__version__ = '0.1.0'
