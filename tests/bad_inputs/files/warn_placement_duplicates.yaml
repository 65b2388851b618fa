study: tiny
cameras:
- &id001
  candidate: 0
- *id001
- *id001
- *id001
- *id001
- *id001
- *id001
- *id001
