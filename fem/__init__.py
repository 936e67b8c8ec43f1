"""Electro-quasi-static finite-element solver on tetrahedral meshes (scikit-fem).

Takes a tissue-tagged mesh, admittivities and electrodes; knows nothing of anatomy.
See ``../shared/DESIGN.md`` for the planned modules (mesh, assemble, electrodes, solve,
tetrapolar, sensitivity, export).
"""
