environment: [unclosed
