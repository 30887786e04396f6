# A scene must be a map, not a list.
- liver
- kidney
