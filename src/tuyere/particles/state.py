"""The particle state: spheres (the contact primitive) and, for clumps, the rigid bodies they make up."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numba
import numpy as np
from scipy.spatial.transform import Rotation


@dataclass(eq=False)
class RigidBodies:
    """B rigid bodies (clumps), each the union of S_b overlapping sub-spheres (rows of a `ParticleState`).

    Bodies are never re-sorted: body b is row b of every array here, and its sub-spheres are the ids
    ``start[b]:start[b+1]`` of the particle state (``ParticleState.ids``), wherever the list builds have
    moved their rows (``row``). The body frame is the principal frame of the union, its origin the centre of
    mass; a sub-sphere's centre is x_k = X + R(q) c_k, its velocity V + omega x (x_k - X), its spin omega.

    Attributes
    ----------
    position : ndarray of shape (B, 3), m
        Centres of mass X (z wrapped into the periodic slot each step).
    velocity : ndarray of shape (B, 3), m/s
    orientation : ndarray of shape (B, 4)
        Unit quaternions q = (w, x, y, z) turning the body frame into the space frame.
    angular_momentum : ndarray of shape (B, 3), kg m^2/s
        L about the centre of mass, space frame: the integrated state (`tuyere.particles.rigid`).
    angular_velocity : ndarray of shape (B, 3), rad/s
        omega = R (R^T L / I), space frame (kept with L).
    mass : ndarray of shape (B,), kg
    inertia : ndarray of shape (B, 3), kg m^2
        Principal moments I_1, I_2, I_3 of the union (overlaps counted once).
    volume : ndarray of shape (B,), m^3
        The union's volume.
    force : ndarray of shape (B, 3), N
        Contacts + gravity at the current positions (for the next half kick; no external force).
    torque : ndarray of shape (B, 3), N m
        About the centre of mass, space frame.
    start : ndarray of shape (B + 1,), int64
        Sub-sphere ids of body b: start[b] .. start[b+1] - 1.
    offset : ndarray of shape (N, 3), m
        Each sub-sphere's centre c_k in its body's frame, by id.
    share : ndarray of shape (N,), m^3
        Each sub-sphere's share of its body's volume, by id (they sum to the body's volume; what the
        void fraction and the bed's solid fraction count).
    row : ndarray of shape (N,), int64
        The row of the particle state holding sub-sphere id k (refreshed at each list build).
    """

    position: np.ndarray
    velocity: np.ndarray
    orientation: np.ndarray
    angular_momentum: np.ndarray
    angular_velocity: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    volume: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    start: np.ndarray
    offset: np.ndarray
    share: np.ndarray
    row: np.ndarray

    @property
    def count(self) -> int:
        return self.position.shape[0]

    def copy(self) -> RigidBodies:
        return RigidBodies(**{f.name: getattr(self, f.name).copy() for f in fields(self)})


@dataclass(eq=False)
class MeshContacts:
    """The near-triangle list of the mesh walls (`tuyere.particles.mesh`), rows in the particle order.

    Attributes
    ----------
    offsets : ndarray of shape (N + 1,), int64
        CSR row starts.
    entries : ndarray of shape (capacity,), int64
        t + T (g + 2^20): triangle t (of T) within skin of the sphere at the last build, in the z image g.
    shear : ndarray of shape (capacity, 3), m
        The tangential spring of each (particle, triangle) contact.
    feature : ndarray of shape (capacity, 4), int64
        Scratch of the force loop: the feature each contact touches, and whether it counts.
    built : ndarray of shape (1,), s
        The time of the last build.
    """

    offsets: np.ndarray
    entries: np.ndarray
    shear: np.ndarray
    feature: np.ndarray
    built: np.ndarray

    @classmethod
    def create(cls, n: int, capacity: int) -> MeshContacts:
        """An empty list for n particles."""
        return cls(np.zeros(n + 1, np.int64), np.zeros(capacity, np.int64), np.zeros((capacity, 3)),
                   np.zeros((capacity, 4), np.int64), np.zeros(1))

    def copy(self) -> MeshContacts:
        return MeshContacts(**{f.name: getattr(self, f.name).copy() for f in fields(self)})

    def grow(self, needed: int) -> None:
        """Reallocate for at least ``needed`` entries (x1.3), keeping the list and its springs."""
        cap = int(needed * 1.3) + 16
        m = int(self.offsets[-1])
        entries, shear = np.zeros(cap, np.int64), np.zeros((cap, 3))
        entries[:m], shear[:m] = self.entries[:m], self.shear[:m]
        self.entries, self.shear, self.feature = entries, shear, np.zeros((cap, 4), np.int64)


@dataclass(eq=False)
class ParticleState:
    """Spheres, their contacts and their neighbour list (float64, SI units).

    The spheres are the contact primitive. With ``bodies`` (clumps), each sphere is a sub-sphere of a rigid
    body (`RigidBodies`): its ``body`` row names it, its position and velocity follow the body's, its
    ``mass`` and ``inertia`` are the body's (what the contact law's reduced mass and rolling guard see:
    the mass that moves when the contact pushes, as LIGGGHTS's multisphere does), and sub-spheres of one
    body never contact each other.

    The arrays are updated in place by `DEMSystem.step`. Particles are kept in
    cell-sorted order: each neighbour-list build permutes every per-particle
    array (and the contact history) consistently; ``ids`` gives each row's
    original index (``pos[np.argsort(ids)]`` is the packing's order).

    Attributes
    ----------
    position : ndarray of shape (N, 3), m
        Centres. z is wrapped into the periodic slot at each list build, so it
        may lie up to skin/2 outside [z0, z0 + thickness) in between.
    velocity : ndarray of shape (N, 3), m/s
    angular_velocity : ndarray of shape (N, 3), rad/s
    radius : ndarray of shape (N,), m
    mass : ndarray of shape (N,), kg
    inertia : ndarray of shape (N,), kg m^2
        0.4 m R^2.
    force : ndarray of shape (N, 3), N
        Contact + gravity forces at the current positions (velocity Verlet
        keeps them for the next half kick; an external force is not included).
    torque : ndarray of shape (N, 3), N m
        Contact and rolling-resistance torques about the centres.
    ids : ndarray of shape (N,), int64
        Original index of each row.
    time : float, s
    step : int
        Steps taken since the packing.
    builds : int
        Neighbour-list builds so far.
    wall_shear : ndarray of shape (N, W, 3), m
        Tangential spring of each particle's contact with each wall.
    offsets : ndarray of shape (N + 1,), int64
        CSR row starts of the half neighbour list.
    neighbours : ndarray of shape (capacity,), int32
        Row i holds neighbours[offsets[i]:offsets[i+1]], all j > i.
    shear : ndarray of shape (capacity, 3), m
        Tangential spring of each listed pair (of i relative to j).
    reference_position : ndarray of shape (N, 3), m
        Positions at the last build; the list is rebuilt when a particle has
        moved more than skin/2 from here.
    wall_flags : ndarray of shape (N,), int64
        Bit w set: wall w was within skin of the particle at the last build.
    chunk : ndarray of shape (C + 1,), int64
        Row ranges of the C force chunks (balanced by pair count).
    span : ndarray of shape (C,), int64
        End of the index range chunk c writes forces to.
    list_built : bool
        False until the first build (a fresh state).
    body : ndarray of shape (N,), int64, or None
        Clumps: the body of each row (permuted with the rows). None for spheres.
    bodies : RigidBodies or None
        Clumps: the rigid bodies. None for spheres.
    mesh_contacts : MeshContacts or None
        The near-triangle list of a system with mesh walls (made at its first step, checkpointed with
        the state). None without.
    """

    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    ids: np.ndarray
    wall_shear: np.ndarray
    offsets: np.ndarray
    neighbours: np.ndarray
    shear: np.ndarray
    reference_position: np.ndarray
    wall_flags: np.ndarray
    chunk: np.ndarray
    span: np.ndarray
    time: float = 0.0
    step: int = 0
    builds: int = 0
    list_built: bool = False
    body: np.ndarray | None = None
    bodies: RigidBodies | None = None
    mesh_contacts: MeshContacts | None = None

    @classmethod
    def create(cls, position, radius, density, *, velocity=None, angular_velocity=None, n_walls=0,
               capacity=None, chunks=None) -> ParticleState:
        """A fresh state: spheres at rest (unless given) with no contact history.

        Parameters
        ----------
        position : array_like of shape (N, 3), m
        radius : array_like of shape (N,), m
        density : float or array_like of shape (N,), kg/m^3
        velocity, angular_velocity : array_like of shape (N, 3), optional
        n_walls : int
            Walls of the system that will step this state.
        capacity : int, optional
            Initial neighbour-list capacity (pairs); grown when it overflows.
        chunks : int, optional
            Force chunks C (default: numba's thread count). Results are
            bit-for-bit reproducible for a given C, whatever the thread count.
        """
        pos = np.array(position, dtype=np.float64).reshape(-1, 3)
        n = pos.shape[0]
        rad = np.array(np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,)))
        rho = np.broadcast_to(np.asarray(density, dtype=np.float64), (n,))
        mass = 4.0 / 3.0 * math.pi * rad**3 * rho
        vec = lambda a: np.zeros((n, 3)) if a is None else np.array(a, dtype=np.float64).reshape(n, 3)
        nc = int(chunks or numba.get_num_threads())
        cap = int(capacity if capacity is not None else 8 * n + 16)
        return cls(
            position=pos, velocity=vec(velocity), angular_velocity=vec(angular_velocity), radius=rad,
            mass=mass, inertia=0.4 * mass * rad**2, force=np.zeros((n, 3)), torque=np.zeros((n, 3)),
            ids=np.arange(n, dtype=np.int64),
            wall_shear=np.zeros((n, n_walls, 3)), offsets=np.zeros(n + 1, np.int64),
            neighbours=np.zeros(cap, np.int32), shear=np.zeros((cap, 3)),
            reference_position=pos.copy(), wall_flags=np.zeros(n, np.int64),
            chunk=np.zeros(nc + 1, np.int64), span=np.zeros(nc, np.int64),
        )

    @classmethod
    def create_clumps(cls, position, orientation, *, offset, radius, share, start, inertia, density, velocity=None,
                      angular_velocity=None, n_walls=0, capacity=None, chunks=None) -> ParticleState:
        """A fresh state of B clumps at rest (unless given) with no contact history.

        Parameters
        ----------
        position : array_like of shape (B, 3), m
            Centres of mass.
        orientation : array_like of shape (B, 4)
            Unit quaternions (w, x, y, z), body frame to space frame.
        offset : array_like of shape (N, 3), m
            Sub-sphere centres in their body's principal frame (centre of mass at the origin), body 0's
            first, then body 1's, ...
        radius, share : array_like of shape (N,), m and m^3
            Sub-sphere radii, and their shares of their body's volume.
        start : array_like of shape (B + 1,), int
            Body b's sub-spheres are offset[start[b]:start[b+1]].
        inertia : array_like of shape (B, 3), m^5
            Principal moments of each union per unit density (I / rho).
        density : float or array_like of shape (B,), kg/m^3
        velocity, angular_velocity : array_like of shape (B, 3), optional
            Of the centres of mass, and the spin (space frame).
        n_walls, capacity, chunks
            As `create`.
        """
        start = np.asarray(start, np.int64)
        pos = np.array(position, dtype=np.float64).reshape(-1, 3)
        nb = pos.shape[0]
        q = np.array(orientation, dtype=np.float64).reshape(nb, 4)
        q /= np.linalg.norm(q, axis=1)[:, None]
        off = np.array(offset, dtype=np.float64).reshape(-1, 3)
        share = np.array(share, dtype=np.float64).reshape(-1)
        body = np.repeat(np.arange(nb, dtype=np.int64), np.diff(start))
        rho = np.broadcast_to(np.asarray(density, dtype=np.float64), (nb,))
        volume = np.add.reduceat(share, start[:-1]) if nb else np.zeros(0)
        mass = rho * volume
        inertia = rho[:, None] * np.array(inertia, dtype=np.float64).reshape(nb, 3)
        vec = lambda a: np.zeros((nb, 3)) if a is None else np.array(a, dtype=np.float64).reshape(nb, 3)
        vel, omega = vec(velocity), vec(angular_velocity)
        rot = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()  # scipy: scalar last
        # L = R I R^T omega
        mom = np.einsum("bij,bj->bi", rot, inertia * np.einsum("bji,bj->bi", rot, omega))
        lever = np.einsum("nij,nj->ni", rot[body], off)
        sub_pos = pos[body] + lever
        state = cls.create(sub_pos, radius, 1.0, velocity=vel[body] + np.cross(omega[body], lever),
                           angular_velocity=omega[body], n_walls=n_walls, capacity=capacity, chunks=chunks)
        state.mass = mass[body].copy()
        state.inertia = inertia.min(axis=1)[body].copy()
        state.body = body
        state.bodies = RigidBodies(
            position=pos, velocity=vel, orientation=q, angular_momentum=mom, angular_velocity=omega.copy(),
            mass=mass, inertia=inertia, volume=volume, force=np.zeros((nb, 3)), torque=np.zeros((nb, 3)),
            start=start.copy(), offset=off, share=share, row=np.arange(len(share), dtype=np.int64))
        return state

    @property
    def count(self) -> int:
        """Spheres (sub-spheres of clumps included)."""
        return self.position.shape[0]

    @property
    def n_bodies(self) -> int:
        """Particles as the bed counts them: the clumps, or the spheres."""
        return self.count if self.bodies is None else self.bodies.count

    def solid_volume(self) -> np.ndarray:
        """(N,) m^3: each row's solid volume, 4/3 pi R^3, or a sub-sphere's share of its clump
        (overlaps counted once)."""
        if self.bodies is None:
            return 4.0 / 3.0 * math.pi * self.radius**3
        return self.bodies.share[self.ids]

    @property
    def n_pairs(self) -> int:
        """Pairs in the neighbour list."""
        return int(self.offsets[-1])

    def copy(self) -> ParticleState:
        """A deep copy."""
        return ParticleState(**{f.name: (v.copy() if isinstance(v := getattr(self, f.name),
                                                                  (np.ndarray, RigidBodies, MeshContacts))
                                         else v) for f in fields(self)})

    def with_chunks(self, chunks: int) -> ParticleState:
        """A copy whose pair loop runs in ``chunks`` force chunks (its list rebuilt at the next step, the
        contact history kept). The chunk count is part of a run's arithmetic (the force sums' order): a
        state keeps the C it was created with, so that its run is bit for bit at any thread count; a bed
        settled on one thread has C = 1, and its pair loop runs on one thread. The bench takes C = its threads."""
        out = self.copy()
        out.chunk, out.span, out.list_built = np.zeros(chunks + 1, np.int64), np.zeros(chunks, np.int64), False
        return out

    def changed(self, keep: np.ndarray, added: ParticleState) -> ParticleState:
        """A state of the rows ``keep`` (N,) bool, in their order, and the rows of ``added`` (a fresh state
        of the same kind, spheres or clumps, `create`/`create_clumps`) after them: the particles the
        discharge leaves and the feed adds (`tuyere.particles.flow`). Of clumps, ``keep`` takes or leaves
        each body whole.

        The kept rows keep everything: velocities, forces, wall and mesh-wall springs, and the springs of the pairs of
        two kept rows (the list's rows renumbered, its capacity kept); the added rows have no contact
        history. The ids (and the bodies) are renumbered 0.. in their order, the kept first. The state
        keeps its C force chunks (part of its run's arithmetic) and its list is rebuilt, and the forces
        computed, at the next step (`DEMSystem.prepare`).
        """
        keep = np.asarray(keep, bool)
        n, m, kept = self.count, self.n_pairs, int(keep.sum())
        row = np.cumsum(keep) - 1  # the new row of each kept row
        i = np.repeat(np.arange(n), np.diff(self.offsets))
        j = self.neighbours[:m].astype(np.int64)
        pair = keep[i] & keep[j]  # the rows stay in order: j > i still
        offsets = np.zeros(kept + added.count + 1, np.int64)
        offsets[1:kept + 1] = np.cumsum(np.bincount(row[i[pair]], minlength=kept))
        offsets[kept + 1:] = offsets[kept]
        neighbours, shear = np.zeros_like(self.neighbours), np.zeros_like(self.shear)
        neighbours[:pair.sum()] = row[j[pair]]
        shear[:pair.sum()] = self.shear[:m][pair]
        by_id = np.empty(n, bool)
        by_id[self.ids] = keep
        ids = (np.cumsum(by_id) - 1)[self.ids[keep]]
        join = lambda name: np.concatenate([getattr(self, name)[keep], getattr(added, name)])
        out = ParticleState(
            position=join("position"), velocity=join("velocity"), angular_velocity=join("angular_velocity"),
            radius=join("radius"), mass=join("mass"), inertia=join("inertia"), force=join("force"),
            torque=join("torque"), ids=np.concatenate([ids, added.ids + kept]), wall_shear=join("wall_shear"),
            offsets=offsets, neighbours=neighbours, shear=shear, reference_position=join("reference_position"),
            wall_flags=join("wall_flags"), chunk=np.zeros_like(self.chunk), span=np.zeros_like(self.span),
            time=self.time, step=self.step, builds=self.builds, list_built=False)
        if self.mesh_contacts is not None:  # the kept rows' near triangles and their springs
            mc = self.mesh_contacts
            counts = np.diff(mc.offsets)
            row_kept = np.repeat(keep, counts)
            k = int(row_kept.sum())
            mesh_offsets = np.zeros(kept + added.count + 1, np.int64)
            mesh_offsets[1:kept + 1] = np.cumsum(counts[keep])
            mesh_offsets[kept + 1:] = mesh_offsets[kept]
            entries, mesh_shear = np.zeros_like(mc.entries), np.zeros_like(mc.shear)
            entries[:k] = mc.entries[:mc.offsets[-1]][row_kept]
            mesh_shear[:k] = mc.shear[:mc.offsets[-1]][row_kept]
            out.mesh_contacts = MeshContacts(mesh_offsets, entries, mesh_shear, np.zeros_like(mc.feature), mc.built.copy())
        if self.bodies is None:
            return out
        b, new = self.bodies, added.bodies
        whole = np.zeros(b.count, bool)
        whole[self.body[keep]] = True
        if np.any(whole[self.body[~keep]]):
            raise ValueError("ParticleState.changed: keep takes or leaves each clump whole")
        out.body = np.concatenate([(np.cumsum(whole) - 1)[self.body[keep]], added.body + int(whole.sum())])
        cat = lambda name: np.concatenate([getattr(b, name)[whole], getattr(new, name)])
        sizes = np.concatenate([np.diff(b.start)[whole], np.diff(new.start)])
        row = np.empty(out.count, np.int64)
        row[out.ids] = np.arange(out.count)
        out.bodies = RigidBodies(
            **{name: cat(name) for name in ("position", "velocity", "orientation", "angular_momentum",
                                            "angular_velocity", "mass", "inertia", "volume", "force", "torque")},
            start=np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
            offset=np.concatenate([b.offset[by_id], new.offset]), share=np.concatenate([b.share[by_id], new.share]),
            row=row)
        return out

    def grow_list(self, needed: int) -> None:
        """Reallocate the neighbour list for at least ``needed`` pairs (x1.3),
        keeping the current list and its contact history."""
        cap = int(needed * 1.3) + 16
        nbr = np.zeros(cap, np.int32)
        shear = np.zeros((cap, 3))
        m = self.n_pairs
        nbr[:m] = self.neighbours[:m]
        shear[:m] = self.shear[:m]
        self.neighbours, self.shear = nbr, shear


def kinetic_energy(state: ParticleState) -> float:
    """Translational + rotational kinetic energy, J: sum 1/2 m |v|^2 + 1/2 I |omega|^2 over
    spheres, or 1/2 M |V|^2 + 1/2 omega . L over clumps."""
    if state.bodies is not None:
        b = state.bodies
        v2 = np.einsum("ij,ij->i", b.velocity, b.velocity)
        return float(0.5 * (b.mass @ v2) + 0.5 * np.einsum("ij,ij->", b.angular_velocity, b.angular_momentum))
    v2 = np.einsum("ij,ij->i", state.velocity, state.velocity)
    w2 = np.einsum("ij,ij->i", state.angular_velocity, state.angular_velocity)
    return float(0.5 * (state.mass @ v2 + state.inertia @ w2))
