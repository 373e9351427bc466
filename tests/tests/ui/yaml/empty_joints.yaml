name: bad
joints: []
