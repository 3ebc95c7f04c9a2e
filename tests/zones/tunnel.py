"""A small 2D wind tunnel for the open-boundary tests: uniform flow along x through a box periodic in y,
fed by an inlet on -x and drained by an outlet on +x, 40 particles across (y: two slabs must each hold the halo
reach). h = 1.7 dp: the buffers are 4 layers (0.04 m)."""

TUNNEL = """
[case]
name = "tunnel"
dim = 2
[domain]
min = [-0.05, 0.0]
max = [0.45, 0.4]
periodic = [false, true]
slab_axis = {slab_axis}
[fluid]
rho0 = 1.0
nu = 1e-3
[[fluid.blocks]]
min = [0.0, 0.0]
max = [0.4, 0.4]
velocity = [1.0, 0.0]
[[inlets]]
face = "-x"
min = [-0.05, 0.0]
max = [0.0, 0.4]
speed = 1.0
[[outlets]]
face = "+x"
min = [0.4, 0.0]
max = [0.45, 0.4]
density = "extrapolated"
[numerics]
dp = 0.01
sound_speed = 20.0
viscosity = "laminar"
[run]
t_end = 1.0
vtu = false
pictures = false
"""


def tunnel_toml(slab_axis: int = -1) -> str:
    return TUNNEL.format(slab_axis=slab_axis)

ACROSS = 40   # particle rows along y
LENGTH = 40   # fluid columns along x
OUTLET_PLANE = 0.4
