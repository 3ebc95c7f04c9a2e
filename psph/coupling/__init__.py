"""The coupling room: the one package that joins the fluid (psph.physics, psph.assemble) and the structures
(psph.solid). The fluid kernels know nothing of elements, and psph.solid knows nothing of SPH or MPI; what
the two must agree on lives here.

    films   thin films (a plate or wing far thinner than dp, with fluid on both faces): their wall particles,
            one set of layers per face, and the side labels that keep each face's fluid to its own side
"""
