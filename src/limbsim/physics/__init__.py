"""The physics layer: compiled scalar terms, closed-form dynamics, the state layout and the generator
of the right-hand side.
"""
