"""Turning plans into something a robot runs: state machines with recovery."""
