"""The model layer: subject, anthropometric tables, passive sets, chains, muscles and the scenario
format (pure, frozen data).
"""
