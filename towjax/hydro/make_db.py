"""Regenerate the hydrodynamic databases with capytaine (linear potential-flow BEM).

    python -m towjax.hydro.make_db [--hull barge_1B] [--out towjax/presets/hydro] [--froude-krylov-only]

Needs the optional extra ``bem`` (``pip install '.[bem]'``, capytaine >= 2); the package itself
only reads the result (``towjax.hydro.database``). For each hull: a documented panel mesh of the
wetted surface (a lid on the waterplane removes the irregular frequencies), the radiation
problems of the 6 rigid-body modes at each frequency and at infinite frequency, the diffraction
problems at each heading, and the hydrostatic stiffness of the same mesh. Everything is turned
into the project's frames before it is written (``towjax.hydro.database`` for the conventions):

- capytaine's body axes are x forward, y port, z up; towjax's are x forward, y starboard, z down:
  T = diag(1, -1, -1, 1, -1, -1) maps the 6 DOFs (surge, sway, heave, roll, pitch, yaw), and
  every matrix becomes T M T, every force vector T f;
- capytaine's wave direction beta goes from x towards its y (port); towjax's relative heading
  (travel-to direction minus ship heading) goes towards starboard: heading = -beta;
- capytaine writes a harmonic f(t) = Re(F exp(-i w t)) for the wave eta = Re(a exp(-i w t)) at the
  origin; towjax writes f(t) = Re(F a exp(i w t)) for eta = a cos(w t): F_towjax = T conj(F_capytaine).

Hulls (``HULLS``): ``barge_1B``: the barge 1B of seeds 002 and 003 (Fitriadhy et al., towed barge in head
waves; Table 1 of seed 002: L = 60.96 m, B = 10.67 m, d = 2.74 m full scale, model 1:50), taken as
a rectangular box of those dimensions; reference point (origin, rotation centre and centre of
gravity) at the waterline amidships on the centreline (KG = d, an assumption of this database:
the seeds give no KG); deep water; sea water 1025 kg/m^3. ``barge_1B_raked`` and ``barge_2B_raked``:
the same barges with raked ends that displace the seeds' volumes (``raked_mesh``). ``barge_yoon_kim`` and
``tug_yoon_kim``: the towed barge (a box) and the tug (a Wigley hull of the same length, breadth
and draft, close to its displacement) of seed 001, with the same reference point convention.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

RHO = 1025.0  # kg/m^3 (towjax.physics.wave_kinematics.WATER_DENSITY)
G = 9.80665  # m/s^2
DOFS = ("Surge", "Sway", "Heave", "Roll", "Pitch", "Yaw")
FLIP = np.array([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])  # capytaine (x fwd, y port, z up) -> towjax (y stbd, z down)

HULLS = {
    "barge_1B": {
        "description": "barge 1B of seeds 002/003 as a box, L 60.96 m x B 10.67 m x d 2.74 m (seed 002 Table 1)",
        "shape": "box",
        "length_m": 60.96,
        "breadth_m": 10.67,
        "draft_m": 2.74,
        "panel_target_m": 2.0,  # panel edge target on the wetted surface
        # linspace(start, stop, n); above ~2.3 rad/s this mesh shows a spurious resonance
        "frequencies_rad_s": (0.1, 2.2, 43),
        "headings_deg": (0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0),
        "depth_m": float("inf"),
    },
    "barge_2B": {
        "description": "barge 2B of seed 003 (asymmetrical bridle, Table 1) as a box, L 61.05 m x B 21.34 m x d 2.74 m "
        "(model 1.221 x 0.427 x 0.0548 m at 1:50; the printed breadth 0.213 m contradicts L/B = 2.86 and the volume)",
        "shape": "box",
        "length_m": 61.05,
        "breadth_m": 21.34,
        "draft_m": 2.74,
        # coarser than barge_1B (2.0 m) to keep the run short on two shared cores: 25 x 9 x 2 panels,
        # 361 on the hull, ~11 s; the band stops at 1.9 rad/s because at 2.1-2.15 rad/s this mesh's
        # heave damping jumps (0.95e6, then -1.24e6 kg/s: under-resolved waves, panel > wavelength / 8)
        "panel_target_m": 2.5,
        "frequencies_rad_s": (0.1, 1.9, 37),
        "headings_deg": (0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0),
        "depth_m": float("inf"),
    },
    "barge_yoon_kim": {
        "description": "towed barge of seed 001 (Yoon & Kim 2012, Table 1) as a box, L 48 m x B 15 m x d 1.0 m",
        "shape": "box",
        "length_m": 48.0,
        "breadth_m": 15.0,
        "draft_m": 1.0,
        "panel_target_m": 1.6,
        "frequencies_rad_s": (0.1, 2.5, 49),
        "headings_deg": (0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0),
        "depth_m": float("inf"),
    },
    "tug_yoon_kim": {
        "description": "tug of seed 001 (Yoon & Kim 2012, Table 1: L 20 m, B 4.30 m, d 1.02 m, 41.7 t) as a Wigley "
        "hull y = B/2 (1 - (2x/L)^2)(1 - (z/d)^2): block coefficient 4/9, 39.9 t displaced (4 % under the table)",
        "shape": "wigley",
        "length_m": 20.0,
        "breadth_m": 4.30,
        "draft_m": 1.02,
        # 0.35 m: at 3.8 rad/s heave A and B change by 0.7 and 2 % from 0.35 to 0.25 m panels, but by
        # 6 and 9 % from 0.7 to 0.35 m (the 0.7 m mesh made the table's top inconsistent with
        # Kramers-Kronig by 14 %); above ~4.5 rad/s irregular frequencies of the waterplane
        # (from about 3.4 rad/s, k = pi / B) survive the lid on these meshes: the table stops at 4
        "panel_target_m": 0.35,
        "frequencies_rad_s": (0.2, 4.0, 39),
        "headings_deg": (0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0),
        "depth_m": float("inf"),
    },
}

# The seeds' barges with raked ends (issue 25): the seeds give Cb = 0.92 (seed 002's volume
# 1646.2 m^3 against the box's L B d = 1782.2 m^3; seed 003's 3292.4 against 3569.7) and a body
# plan that is a drawing only; towjax.hydro.make_db.raked_mesh takes a rectangular section
# throughout and a flat bottom that rises linearly to the waterline over the last r metres at
# each end, r = L (1 - V / (L B d)) so that the mesh displaces the table's volume (Cb = 1 - r / L),
# the same at bow and stern so that the centre of buoyancy stays amidships, where the model puts
# the centre of gravity (seed 002's X_G = 1.04 m abaft, 1.7 % of L, is not represented, as with
# the box). The waterplane stays L x B: the rakes reach the waterline at the ends. Dimensions,
# panels, band and headings are the boxes'.
HULLS["barge_1B_raked"] = {
    **HULLS["barge_1B"], "shape": "raked", "volume_m3": 1646.2,
    "description": "barge 1B of seeds 002/003 with raked ends: L 60.96 m x B 10.67 m x d 2.74 m, the bottom "
    "rising linearly to the waterline over the last 4.65 m at bow and stern (Cb = 0.924, seed 002 Table 1's "
    "volume 1646.2 m^3)",
}  # fmt: skip
HULLS["barge_2B_raked"] = {
    **HULLS["barge_2B"], "shape": "raked", "volume_m3": 3292.4,
    "description": "barge 2B of seed 003 with raked ends: L 61.05 m x B 21.34 m x d 2.74 m, the bottom rising "
    "linearly to the waterline over the last 4.74 m at bow and stern (Cb = 0.922, the volume 3292.4 m^3 of "
    "seed 000's barge 2B at full scale)",
}  # fmt: skip


def box_mesh(length: float, breadth: float, draft: float, panel: float):
    """Wetted surface of a box and its waterplane lid (capytaine axes, origin at the waterline)."""
    import capytaine as cpt

    nx, ny, nz = (max(2, int(np.ceil(s / panel))) for s in (length, breadth, draft))
    full = cpt.mesh_parallelepiped(size=(length, breadth, 2 * draft), resolution=(nx, ny, 2 * nz), center=(0, 0, 0))
    hull = full.immersed_part()
    lid = hull.generate_lid(z=-0.01 * draft)
    return hull, lid, (nx, ny, nz)


class _Vertices:
    """A mesh's vertex list that gives each point (rounded to 1e-9 m) one index: calling it with a
    point returns the index, appending the point the first time, so panels share their corners."""

    def __init__(self) -> None:
        self.index: dict[tuple[float, ...], int] = {}
        self.points: list[tuple[float, float, float]] = []

    def __call__(self, p: tuple[float, float, float]) -> int:
        key = tuple(np.round(p, 9))
        if key not in self.index:
            self.index[key] = len(self.points)
            self.points.append(p)
        return self.index[key]


def wigley_mesh(length: float, breadth: float, draft: float, panel: float):
    """Wetted surface of the Wigley hull y = +-B/2 (1 - (2x/L)^2)(1 - (z/d)^2), -d <= z <= 0, and its
    waterplane lid (capytaine axes, origin at the waterline amidships): quadrilateral panels on an
    (x, z) grid, x cosine-spaced (finer at the ends), the keel and stems shared by both sides."""
    import capytaine as cpt

    nx = max(4, int(np.ceil(length / panel)))
    nz = max(5, int(np.ceil(2.0 * draft / panel)))  # the sections are curved: finer vertically
    x = -0.5 * length * np.cos(np.linspace(0.0, np.pi, nx + 1))
    z = np.linspace(-draft, 0.0, nz + 1)
    xx, zz = np.meshgrid(x, z, indexing="ij")
    yy = 0.5 * breadth * (1 - (2 * xx / length) ** 2) * (1 - (zz / draft) ** 2)
    vertex = _Vertices()

    faces = []
    for side in (1.0, -1.0):
        for i in range(nx):
            for k in range(nz):
                quad = [
                    (xx[a, b], side * yy[a, b], zz[a, b]) for a, b in ((i, k), (i + 1, k), (i + 1, k + 1), (i, k + 1))
                ]
                ids = [vertex(p) for p in quad]
                if side < 0:
                    ids = ids[::-1]  # outward normals on both sides
                if len(set(ids)) >= 3:
                    faces.append(ids + [ids[-1]] if len(set(ids)) == 3 else ids)
    mesh = cpt.Mesh(vertices=np.asarray(vertex.points), faces=np.asarray(faces), name="wigley")
    if np.mean(mesh.faces_normals[:, 1] * np.sign(mesh.faces_centers[:, 1] + 1e-12)) < 0:
        # inward: reverse every panel's vertex order (capytaine 3's Mesh has no flip_normals)
        mesh = cpt.Mesh(vertices=np.asarray(vertex.points), faces=np.asarray(faces)[:, ::-1], name="wigley")
    lid = mesh.generate_lid(z=-0.01 * draft)
    return mesh, lid, (nx, 0, nz)


def rake_length(length: float, breadth: float, draft: float, volume: float) -> float:
    """Length r [m] of each end's rake of ``raked_mesh`` that displaces ``volume`` [m^3]:
    V = B d (L - r) (two wedges of B d r / 2 removed from the box), so r = L (1 - V / (L B d))."""
    r = length * (1.0 - volume / (length * breadth * draft))
    if not 0.0 < r < 0.5 * length:
        raise ValueError(f"volume_m3: {volume!r} needs a rake of {r:.3g} m, outside (0, L/2) for L = {length!r} m")
    return r


def raked_mesh(length: float, breadth: float, draft: float, panel: float, volume: float):
    """Wetted surface of a barge with rectangular sections and raked ends, and its waterplane lid
    (capytaine axes: x forward, y port, z up, origin at the waterline amidships). The bottom is flat
    (z = -d) between x = -L/2 + r and L/2 - r and rises linearly to the waterline at x = +-L/2,
    r = ``rake_length`` (the same at both ends). Quadrilateral panels: the sides on an (x, z) grid
    whose columns shrink to nothing at the ends (triangles there), the bottom and rakes on an
    (x, y) grid; the knuckles x = +-(L/2 - r) are grid lines."""
    import capytaine as cpt

    r = rake_length(length, breadth, draft, volume)
    n_rake = max(2, int(np.ceil(np.hypot(r, draft) / panel)))
    n_flat = max(2, int(np.ceil((length - 2 * r) / panel)))
    x = np.concatenate([np.linspace(-0.5 * length, -0.5 * length + r, n_rake + 1)[:-1],
                        np.linspace(-0.5 * length + r, 0.5 * length - r, n_flat + 1)[:-1],
                        np.linspace(0.5 * length - r, 0.5 * length, n_rake + 1)])  # fmt: skip
    bottom = -draft * np.clip((0.5 * length - np.abs(x)) / r, 0.0, 1.0)
    ny = max(2, int(np.ceil(breadth / panel)))
    nz = max(2, int(np.ceil(draft / panel)))
    y = np.linspace(-0.5 * breadth, 0.5 * breadth, ny + 1)
    vertex = _Vertices()

    faces = []

    def add(quad: list[tuple[float, float, float]]) -> None:
        ids = [vertex(p) for p in quad]
        unique = list(dict.fromkeys(ids))
        if len(unique) == 3:
            faces.append(unique + [unique[-1]])
        elif len(unique) == 4:
            faces.append(ids)

    for i in range(len(x) - 1):
        z0 = bottom[i] * (1 - np.linspace(0.0, 1.0, nz + 1))  # from the bottom up to the waterline
        z1 = bottom[i + 1] * (1 - np.linspace(0.0, 1.0, nz + 1))
        for k in range(nz):
            # starboard side (capytaine y < 0) and port side, each ordered for an outward normal
            add([(x[i], -0.5 * breadth, z0[k]), (x[i + 1], -0.5 * breadth, z1[k]),
                 (x[i + 1], -0.5 * breadth, z1[k + 1]), (x[i], -0.5 * breadth, z0[k + 1])])  # fmt: skip
            add([(x[i], 0.5 * breadth, z0[k]), (x[i], 0.5 * breadth, z0[k + 1]),
                 (x[i + 1], 0.5 * breadth, z1[k + 1]), (x[i + 1], 0.5 * breadth, z1[k])])  # fmt: skip
        for j in range(ny):
            add([(x[i], y[j], bottom[i]), (x[i], y[j + 1], bottom[i]),
                 (x[i + 1], y[j + 1], bottom[i + 1]), (x[i + 1], y[j], bottom[i + 1])])  # fmt: skip
    mesh = cpt.Mesh(vertices=np.asarray(vertex.points), faces=np.asarray(faces), name="raked")
    lid = mesh.generate_lid(z=-0.01 * draft)
    return mesh, lid, (len(x) - 1, ny, nz)


GENERATORS = {"box": "capytaine.mesh_parallelepiped(...).immersed_part()", "wigley": "towjax.hydro.make_db.wigley_mesh",
              "raked": "towjax.hydro.make_db.raked_mesh"}  # fmt: skip


def hull_mesh(name: str):
    """(wetted hull mesh, waterplane lid, resolution) of hull ``name`` (``HULLS``), capytaine axes."""
    spec = HULLS[name]
    dims = (spec["length_m"], spec["breadth_m"], spec["draft_m"], spec["panel_target_m"])
    if spec["shape"] == "raked":
        return raked_mesh(*dims, volume=spec["volume_m3"])
    return {"box": box_mesh, "wigley": wigley_mesh}[spec["shape"]](*dims)


def froude_krylov(name: str, omega: np.ndarray, headings: np.ndarray) -> np.ndarray:
    """The Froude-Krylov part of the excitation, F_FK (Nw, Nh, 6) complex [N/m, N m/m], of hull ``name``
    at ``omega`` (Nw,) [rad/s] and towjax headings ``headings`` (Nh,) [rad]: the incident wave's
    pressure integrated over the wetted mesh (capytaine's ``airy_waves.froude_krylov_force``, no BEM
    solve), in towjax's frames and conventions as the excitation (module docstring). The rest of the
    excitation, F - F_FK, is the diffraction force, which carries STF's forward-speed term
    (``towjax.physics.wave_excitation.diffraction_transfer``)."""
    import capytaine as cpt
    from capytaine.bem.airy_waves import froude_krylov_force

    spec = HULLS[name]
    hull, _, _ = hull_mesh(name)
    body = cpt.FloatingBody(mesh=hull, dofs=cpt.rigid_body_dofs(rotation_center=(0, 0, 0)), center_of_mass=(0, 0, 0))
    out = np.empty((len(omega), len(headings), 6), dtype=complex)
    for i, w in enumerate(omega):
        for j, h in enumerate(headings):
            pb = cpt.DiffractionProblem(body=body, wave_direction=-float(h), omega=float(w), rho=RHO, g=G,
                                        water_depth=spec["depth_m"])  # fmt: skip
            force = froude_krylov_force(pb)
            out[i, j] = np.conj(np.array([force[d] for d in DOFS])) * FLIP
    return out


def add_froude_krylov(name: str, out: Path) -> Path:
    """Add the Froude-Krylov table (``froude_krylov``) to hull ``name``'s database in ``out``, on its
    own frequencies and headings; every other array is written back unchanged (bitwise)."""
    path = out / f"{name}.npz"
    with np.load(path) as data:
        arrays = {k: np.asarray(data[k]) for k in data.files}
    meta = json.loads(str(arrays.pop("meta")))
    arrays["froude_krylov"] = froude_krylov(name, arrays["frequency"], arrays["heading"])
    import capytaine as cpt

    meta["froude_krylov"] = (f"incident-wave pressure over the wetted mesh, capytaine {cpt.__version__} "
                             "airy_waves.froude_krylov_force (python -m towjax.hydro.make_db --froude-krylov-only)")
    np.savez_compressed(path, meta=np.asarray(json.dumps(meta, sort_keys=True)), **arrays)
    return path


def compute(name: str) -> dict:
    """Run capytaine for hull ``name``; return the arrays and metadata of the database (towjax frames)."""
    import capytaine as cpt

    spec = HULLS[name]
    hull, lid, resolution = hull_mesh(name)
    body = cpt.FloatingBody(mesh=hull, lid_mesh=lid, dofs=cpt.rigid_body_dofs(rotation_center=(0, 0, 0)),
                            center_of_mass=(0, 0, 0), name=name)  # fmt: skip
    omega = np.linspace(*spec["frequencies_rad_s"][:2], int(spec["frequencies_rad_s"][2]))
    headings = np.radians(np.asarray(spec["headings_deg"], dtype=float))
    depth = spec["depth_m"]
    solver = cpt.BEMSolver()
    t0 = time.perf_counter()
    rad = [cpt.RadiationProblem(body=body, radiating_dof=d, omega=w, rho=RHO, g=G, water_depth=depth)
           for w in omega for d in DOFS]  # fmt: skip
    dif = [cpt.DiffractionProblem(body=body, wave_direction=-h, omega=w, rho=RHO, g=G, water_depth=depth)
           for w in omega for h in headings]  # fmt: skip
    results = solver.solve_all(rad + dif, progress_bar=False)
    # infinite frequency (phi = 0 on the free surface: no irregular frequencies, and capytaine 2.2
    # cannot pair a lid with it): the same hull without its lid
    bare = cpt.FloatingBody(mesh=hull, dofs=cpt.rigid_body_dofs(rotation_center=(0, 0, 0)), center_of_mass=(0, 0, 0))
    inf = solver.solve_all([cpt.RadiationProblem(body=bare, radiating_dof=d, omega=np.inf, rho=RHO, g=G,
                                                 water_depth=depth) for d in DOFS], progress_bar=False)  # fmt: skip
    ds = cpt.assemble_dataset(results)
    ds_inf = cpt.assemble_dataset(inf)
    elapsed = time.perf_counter() - t0

    def matrix(da):  # (omega, radiating, influenced) -> (omega, influenced i, radiating j), towjax frames
        m = da.transpose("omega", "influenced_dof", "radiating_dof").sel(
            influenced_dof=list(DOFS), radiating_dof=list(DOFS)
        )
        return np.asarray(m.values, dtype=float) * FLIP[:, None] * FLIP[None, :]

    added_mass = matrix(ds["added_mass"])
    damping = matrix(ds["radiation_damping"])
    added_mass_inf = matrix(ds_inf["added_mass"])[0]
    exc = ds["excitation_force"].transpose("omega", "wave_direction", "influenced_dof").sel(influenced_dof=list(DOFS))
    exc_dirs = -np.asarray(exc["wave_direction"].values)  # towjax heading = -beta
    order = np.argsort(exc_dirs)
    excitation = np.conj(np.asarray(exc.values)[:, order, :]) * FLIP  # (omega, heading, dof)
    fk = froude_krylov(name, omega, exc_dirs[order])
    stiffness = np.asarray(body.compute_hydrostatic_stiffness(rho=RHO, g=G).sel(influenced_dof=list(DOFS),
                           radiating_dof=list(DOFS)).values, dtype=float) * FLIP[:, None] * FLIP[None, :]  # fmt: skip
    hydro = body.compute_hydrostatics(rho=RHO, g=G)
    meta = {
        "hull": name,
        "description": spec["description"],
        "shape": spec["shape"],
        "length_m": spec["length_m"],
        "breadth_m": spec["breadth_m"],
        "draft_m": spec["draft_m"],
        "mesh": {"generator": GENERATORS[spec["shape"]], "resolution_xyz": resolution,
                 "panels_hull": int(hull.nb_faces), "panels_lid": int(lid.nb_faces),
                 "panel_target_m": spec["panel_target_m"]},  # fmt: skip
        "reference_point": "waterline amidships on the centreline; rotation centre and centre of gravity (KG = d)",
        "frames": "towjax body axes x forward, y starboard, z down; DOFs surge, sway, heave, roll, pitch, yaw",
        "heading_convention": "relative heading = wave travel-to direction minus ship heading, towards starboard; "
                              "0 following, pi head seas",
        "excitation_convention": "force(t) = Re(F a exp(i(w t + phi))) for eta = a cos(w t + phi) "
                                 "at the reference point",
        "water_density_kg_m3": RHO,
        "gravity_m_s2": G,
        "depth_m": "inf" if not np.isfinite(depth) else depth,
        "displaced_volume_m3": float(hydro["disp_volume"]),
        "waterplane_area_m2": float(hydro["waterplane_area"]),
        "wetted_surface_m2": float(hydro["wet_surface_area"]),
        "capytaine_version": cpt.__version__,
        "solver": "capytaine.BEMSolver() defaults (Delhommeau Green function), lid for irregular frequencies",
        "compute_seconds": round(elapsed, 1),
        "generated_by": "python -m towjax.hydro.make_db",
        "froude_krylov": f"incident-wave pressure over the wetted mesh, capytaine {cpt.__version__} "
                         "airy_waves.froude_krylov_force",
    }  # fmt: skip
    return {
        "frequency": omega,
        "heading": exc_dirs[order],
        "added_mass": added_mass,
        "damping": damping,
        "added_mass_inf": added_mass_inf,
        "excitation": excitation,
        "froude_krylov": fk,
        "hydrostatic_stiffness": stiffness,
        "meta": meta,
    }


def write(db: dict, out: Path) -> Path:
    """Write ``db`` as ``<hull>.npz`` (arrays and the metadata JSON string) in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{db['meta']['hull']}.npz"
    arrays = {k: v for k, v in db.items() if k != "meta"}
    np.savez_compressed(path, meta=np.asarray(json.dumps(db["meta"], sort_keys=True)), **arrays)
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--hull", action="append", choices=sorted(HULLS), help="hull(s) to compute (default all)")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent.parent / "presets" / "hydro")
    parser.add_argument("--froude-krylov-only", action="store_true",
                        help="add the Froude-Krylov table to the existing databases (no BEM solve)")
    args = parser.parse_args(argv)
    for name in args.hull or sorted(HULLS):
        if args.froude_krylov_only:
            print(f"{name}: {add_froude_krylov(name, args.out)} (Froude-Krylov added)")
            continue
        db = compute(name)
        path = write(db, args.out)
        print(f"{name}: {path} ({db['meta']['compute_seconds']} s, {db['meta']['mesh']['panels_hull']} panels)")


if __name__ == "__main__":
    main()
