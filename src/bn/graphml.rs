//! The network's graph as GraphML, the XML graph format that networkx (`read_graphml`),
//! igraph, Gephi, yEd and Cytoscape read: one node per variable with its states, its number
//! of states and its stream's group and kind, one directed edge per arc (parent → child).

use super::network::Network;

/// What GraphML says of a node beyond its name: its stream's group and kind.
pub struct NodeFacts<'a> {
    pub group: &'a str,
    pub kind: &'a str,
}

/// `s` with XML's five special characters escaped.
fn xml(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// GraphML text of `net`'s graph; `facts[v]` is variable `v`'s group and kind. A node's
/// `states` are its state names joined by `,` (a name holding a comma is not split apart by
/// readers that only show the string; `cardinality` says how many there are).
pub fn to_graphml(net: &Network, facts: &[NodeFacts<'_>]) -> String {
    assert_eq!(facts.len(), net.vars.len(), "one NodeFacts per variable");
    let mut s = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
         <graphml xmlns=\"http://graphml.graphdrawing.org/xmlns\">\n\
         \x20 <key id=\"states\" for=\"node\" attr.name=\"states\" attr.type=\"string\"/>\n\
         \x20 <key id=\"cardinality\" for=\"node\" attr.name=\"cardinality\" attr.type=\"int\"/>\n\
         \x20 <key id=\"group\" for=\"node\" attr.name=\"group\" attr.type=\"string\"/>\n\
         \x20 <key id=\"kind\" for=\"node\" attr.name=\"kind\" attr.type=\"string\"/>\n",
    );
    s += &format!(
        "  <graph id=\"{}\" edgedefault=\"directed\">\n",
        xml(&net.name)
    );
    for (v, f) in net.vars.iter().zip(facts) {
        s += &format!(
            "    <node id=\"{}\">\n      <data key=\"states\">{}</data>\n      \
             <data key=\"cardinality\">{}</data>\n      <data key=\"group\">{}</data>\n      \
             <data key=\"kind\">{}</data>\n    </node>\n",
            xml(&v.name),
            xml(&v.states.join(",")),
            v.card(),
            xml(f.group),
            xml(f.kind)
        );
    }
    for (child, parents) in net.parents.iter().enumerate() {
        for &p in parents {
            s += &format!(
                "    <edge source=\"{}\" target=\"{}\"/>\n",
                xml(&net.vars[p].name),
                xml(&net.vars[child].name)
            );
        }
    }
    s + "  </graph>\n</graphml>\n"
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bn::bif::parse_bif;

    #[test]
    fn nodes_carry_states_and_group_edges_run_parent_to_child_and_names_are_escaped() {
        let net = parse_bif(
            "variable a { type discrete [ 2 ] { yes, no }; }\n\
             variable b { type discrete [ 3 ] { x, y, z }; }\n\
             probability ( a ) { table 0.25, 0.75; }\n\
             probability ( b | a ) { (yes) 0.1, 0.2, 0.7; (no) 0.3, 0.3, 0.4; }\n",
            "t.bif",
        )
        .unwrap();
        let facts = [
            NodeFacts {
                group: "O & A",
                kind: "discrete",
            },
            NodeFacts {
                group: "C",
                kind: "continuous",
            },
        ];
        let g = to_graphml(&net, &facts);
        assert!(g.contains("<node id=\"a\">"), "{g}");
        assert!(g.contains("<data key=\"states\">x,y,z</data>"));
        assert!(g.contains("<data key=\"cardinality\">3</data>"));
        assert!(g.contains("<data key=\"group\">O &amp; A</data>"));
        assert!(g.contains("<edge source=\"a\" target=\"b\"/>"));
        assert_eq!(g.matches("<edge ").count(), 1);
        assert_eq!(xml("<\"'&>"), "&lt;&quot;&apos;&amp;&gt;");
    }
}
