%YAML 9.9
--- !<tag:corpus,2026:x> &a [*a, *b]
