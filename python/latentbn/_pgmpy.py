"""A trained network as pgmpy's ``DiscreteBayesianNetwork`` (``Model.to_pgmpy()``)."""


def to_pgmpy(model):
    """The network of ``model`` with its CPTs and state names, for pgmpy's inference and
    structure tools. pgmpy is imported here only: the package does not need it otherwise."""
    from pgmpy.factors.discrete import TabularCPD
    from pgmpy.models import DiscreteBayesianNetwork

    net = DiscreteBayesianNetwork()
    net.add_nodes_from(model.streams)
    net.add_edges_from(model.edges())
    for name in model.streams:
        parents = model.parents(name)
        states = {v: model.states(v) for v in [name, *parents]}
        net.add_cpds(
            TabularCPD(
                variable=name,
                variable_card=len(states[name]),
                # Ours: a row per parent configuration, the last parent fastest; pgmpy's
                # columns enumerate the evidence the same way (the first slowest).
                values=model.cpt(name).T,
                evidence=parents or None,
                evidence_card=[len(states[p]) for p in parents] or None,
                state_names=states,
            )
        )
    net.check_model()
    return net
