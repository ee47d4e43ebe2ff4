"""The panel meshes of ``towjax.hydro.make_db`` rebuild the shipped databases' hulls (capytaine needed;
skipped without the ``bem`` extra): what ``make_db --froude-krylov-only`` integrates over must be the
mesh the database was solved on."""

from __future__ import annotations

import numpy as np
import pytest

from towjax.hydro import database

pytest.importorskip("capytaine")


@pytest.mark.parametrize("hull", database.HULLS)
def test_every_hull_mesh_rebuilds_its_database_with_outward_normals(hull):
    """Each shipped hull's mesh: the database's panel count exactly, its displaced volume to 1e-6
    (observed 1e-12: the same vertices), and outward normals (n . r > 0 on average: the Wigley
    hull's panels come out inward and are reversed, which capytaine 3's Mesh cannot do in place)."""
    from towjax.hydro import make_db

    mesh, _, _ = make_db.hull_mesh(hull)
    meta = database.metadata(hull)
    assert mesh.nb_faces == meta["mesh"]["panels_hull"]
    np.testing.assert_allclose(float(mesh.volume), meta["displaced_volume_m3"], rtol=1e-6)
    assert np.mean(np.sum(mesh.faces_normals * mesh.faces_centers, axis=1)) > 0.0
