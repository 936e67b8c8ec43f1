"""What is simulated: tissue properties, the slab and anatomical wrist geometries, montages.

Builds meshes and properties; knows nothing of solvers.
"""
