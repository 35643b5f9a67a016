"""pen_hand: the pen-wiggling hand as a whole (in-process loop, node graph, recorder and bag, the pen-hand command); see docs/architecture.md."""
