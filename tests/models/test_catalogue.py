"""The model catalogue: every name builds its model, summaries match, reference values fit."""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest

from dynsys.core.model import Model
from dynsys.models import CATALOGUE
from dynsys.models.classic import particle, summary


def test_every_data_file_has_an_entry():
    files = {p.name.removesuffix(".toml")
             for p in (resources.files("dynsys.models") / "data").iterdir()
             if p.name.endswith(".toml")}
    # the particles and the lattice models are built in code (their size is an argument)
    assert set(CATALOGUE) == files | {"particle", "particle3d", "particle3d_deformable",
                                      "lorenz96", "brusselator_1d"}


@pytest.mark.parametrize("key", sorted(CATALOGUE))
def test_entry_builds_its_model_once_and_its_summary_matches(key):
    m = CATALOGUE[key]()
    assert isinstance(m, Model) and CATALOGUE[key]() is m
    s = summary(key)
    assert (s.name, s.kind, s.dim) == (m.name, m.kind, m.dim)
    # the listed citation is the model's, or (for a model listed without building it) an
    # abbreviation made of its parts
    assert all(part in m.citation for part in s.citation.split(", "))


@pytest.mark.parametrize("key", sorted(CATALOGUE))
def test_reference_values_fit_the_model(key):
    m = CATALOGUE[key]()
    reference = m.metadata["reference"]
    assert m.state_vector(reference["initial_state"]).shape == (m.dim,)
    if "ic_box" in reference:
        box = np.array(reference["ic_box"], dtype=float)
        assert box.shape == (m.dim, 2) and np.all(box[:, 0] < box[:, 1])


def test_particle_is_the_reduced_system_with_the_papers_parameters():
    from dynsys.models.particle import IC_BOX, PAPER_PARAMS, reduced_particle

    m, reduced = particle(), reduced_particle()
    assert m.equations == reduced.equations and m.state_names == ("X", "Y", "v", "omega")
    assert m.defaults == PAPER_PARAMS and m.citation == reduced.citation
    assert m.metadata["particle"] == reduced.metadata["particle"]
    assert m.metadata["reference"]["ic_box"] == [list(r) for r in IC_BOX]
    assert "reference" not in reduced.metadata  # the catalogue entry adds it, on a copy
