"""networkx models of who talks to whom: star, caterpillar tree (SoNS) and beacon links."""
