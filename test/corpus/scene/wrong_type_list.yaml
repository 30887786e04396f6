# organs given as a map instead of a list.
name: corpus
organs: {name: liver, shape: "sphere:r=0.05", precision: 0.01}
