# vibrobed deck for Yade 2023.02a: scene "{{name}}", generated from its scene file.
# Aoki & Akiyama, PRL 77, 4166 (1996), with the linear spring-dashpot law: force
# k (d - r) plus Eqs. (3), (4), the normal force cut at zero where the damping
# would make it attract (limit_damping = "normal": what ViscElPhys does), in the
# {{frame}} frame. Run by hand with:  {{python}} bed.py
# This is Yade's own Python importing Yade as a library, not the `yade` launcher:
# so no TCP prompt or XML-RPC server is opened.
import math
import sys

sys.path.insert(1, "{{yade_py}}")
import yade  # noqa: E402
from yade import *  # noqa: E402,F403  (O, the engines and the materials)
from yade import utils  # noqa: E402
from yade.minieigenHP import Vector3  # noqa: E402

DT = {{dt}}
STEPS = {{steps}}
DUMP_EVERY = {{dump_every}}
THERMO_EVERY = {{thermo_every}}
WIDTH = {{width}}
AMPLITUDE = {{amplitude}}
G_S = {{g_s}}
OMEGA = 2.0 * math.pi
LAB = "{{frame}}" == "lab"


def fail(message):
    sys.stderr.write("ERROR: %s\n" % message)
    sys.exit(1)


# A sphere of radius d/2 held in the plane (no z motion, no rotation) is a disc;
# its mass is set to 1 after creation, so no density convention enters.
# ViscElPhys combines two materials' kn, cn, cs in series (k1 k2 / (k1 + k2)):
# each material carries twice the contact's value. ks = 0: the shear force is
# the viscous cs v_t alone, which no Coulomb limit touches.
material = O.materials.append(
    ViscElMat(kn={{kn_material}}, cn={{cn_material}}, ks=0.0, cs={{cs_material}},
              frictionAngle=math.atan(1e12), density=1.0)
)

# Walls are planes touching a disc of radius d/2 when its centre is closer than
# d/2; the paper's wall touches when the centre is closer than d: so each plane
# stands d/2 inside. The same material gives the same kn, cn, cs at a wall.
ids = []
for line in open("bed.csv").read().split("\n")[1:]:
    if not line.strip():
        continue
    i, x, y, vx, vy = line.split(",")
    b = utils.sphere((float(x), float(y), 0.0), 0.5, material=material)
    b.state.blockedDOFs = "zXYZ"
    b.state.vel = Vector3(float(vx), float(vy), 0.0)
    ids.append((int(i), O.bodies.append(b)))
for b in O.bodies:
    b.state.mass = 1.0
bottom = O.bodies.append(utils.wall((0.0, 0.5, 0.0), axis=1, material=material))
sides = [
    O.bodies.append(utils.wall((0.5, 0.0, 0.0), axis=0, material=material)),
    O.bodies.append(utils.wall((WIDTH - 0.5, 0.0, 0.0), axis=0, material=material)),
]
ids.sort()


def drive():
    """The container at t = iter dt: the lab frame moves it as A sin(2 pi t), the
    bottom's position and every wall's velocity set exactly, not integrated (the
    side walls' velocity enters Eq. (4) at a side wall); the container frame holds
    it and adds the pseudo-force to gravity."""
    t = O.iter * DT
    if LAB:
        O.bodies[bottom].state.pos = Vector3(0.0, 0.5 + AMPLITUDE * math.sin(OMEGA * t), 0.0)
        for w in [bottom] + sides:
            O.bodies[w].state.vel = Vector3(0.0, OMEGA * AMPLITUDE * math.cos(OMEGA * t), 0.0)
        newton.gravity = Vector3(0.0, -G_S, 0.0)
    else:
        newton.gravity = Vector3(0.0, -(G_S - OMEGA * OMEGA * AMPLITUDE * math.sin(OMEGA * t)), 0.0)


dump = open("traj.dump", "w")
log = open("log.txt", "w")
log.write("Yade %s, vibrobed deck\n" % yade.config.version)
log.write("Step v_t v_vcmx v_vcmy KinEng v_gapb v_gapl v_gapr\n")


def observe():
    """Between the forces and the integration of step n: the state at t_n.
    NewtonIntegrator is a leapfrog whose stored velocity is v(t_n - dt/2); the
    full-step velocity is that plus a_n dt/2. At n = 0 the stored velocity is the
    given v(0), so it is set back by a_0 dt/2: the leapfrog then takes the same
    first step as velocity Verlet, and every later force sees v(t_n - dt/2), as
    LAMMPS's and the native velocity Verlet's forces do."""
    n = O.iter
    g = newton.gravity
    given = {}
    if n == 0:
        for _, b in ids:
            s = O.bodies[b].state
            given[b] = Vector3(s.vel)
            s.vel = s.vel - (O.forces.f(b) / s.mass + g) * (0.5 * DT)
    if n % DUMP_EVERY and n % THERMO_EVERY:
        return
    y_b = O.bodies[bottom].state.pos[1] - 0.5
    rows = []
    for i, b in ids:
        s = O.bodies[b].state
        # At n = 0 the given velocity itself, not its round trip.
        v = given[b] if n == 0 else s.vel + (O.forces.f(b) / s.mass + g) * (0.5 * DT)
        rows.append((i, s.pos[0], s.pos[1], v[0], v[1]))
    for r in rows:
        if not all(math.isfinite(c) for c in r[1:]):
            fail("disc %d is not finite at step %d" % (r[0], n))
    if n % DUMP_EVERY == 0:
        dump.write("ITEM: TIMESTEP\n%d\nITEM: NUMBER OF ATOMS\n%d\n" % (n, len(rows)))
        dump.write("ITEM: BOX BOUNDS ff ff pp\n")
        dump.write("0 %.16e\n%.16e %.16e\n-0.5 0.5\nITEM: ATOMS id x y vx vy\n" % (WIDTH, -10.0, 10.0))
        dump.write("".join("%d %.16e %.16e %.16e %.16e\n" % r for r in rows))
    if n % THERMO_EVERY == 0:
        m = float(len(rows))
        vcmx = sum(r[3] for r in rows) / m
        vcmy = sum(r[4] for r in rows) / m
        ke = sum(0.5 * (r[3] * r[3] + r[4] * r[4]) for r in rows)
        gaps = (min(r[2] for r in rows) - y_b, min(r[1] for r in rows), WIDTH - max(r[1] for r in rows))
        log.write("%d %.16e %.16e %.16e %.16e %.16e %.16e %.16e\n" % ((n, n * DT, vcmx, vcmy, ke) + gaps))


newton = NewtonIntegrator(damping=0.0, gravity=(0.0, -G_S, 0.0))
O.engines = [
    PyRunner(command="drive()", iterPeriod=1, initRun=True),
    ForceResetter(),
    # A wall moved by setting its position is not seen by the collider's Verlet
    # test (which watches integrated bodies): in the lab frame it runs every step.
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()], verletDist=0.0 if LAB else {{skin}}),
    InteractionLoop(
        [Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
        [Ip2_ViscElMat_ViscElMat_ViscElPhys()],
        [Law2_ScGeom_ViscElPhys_Basic()],
    ),
    PyRunner(command="observe()", iterPeriod=1, initRun=True),
    newton,
]
O.dt = DT
try:
    # One more iteration than steps: its forces give the last state's velocity.
    O.run(STEPS + 1, True)
except Exception as e:  # an engine error, said in one line
    fail(e)
log.write("Loop time of Yade run: %d steps\n" % STEPS)
log.close()
dump.close()
