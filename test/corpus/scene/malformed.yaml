# Malformed YAML: an unclosed flow sequence.
name: corpus
organs: [ {name: liver, shape: "sphere:r=0.05"
