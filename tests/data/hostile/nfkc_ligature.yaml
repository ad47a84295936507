name: look-alike ligature
states: ["ﬁ", fi]
equations:
  "ﬁ": "-fi"
  fi: "1"
