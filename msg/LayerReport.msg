# One layer of a reconstructed organ.
string name                     # layer name ("nucleus", "derm", "skin", ...), innermost first
uint32 count                    # [1] particles in the layer
float64 radius                  # [m] particle radius of the layer
