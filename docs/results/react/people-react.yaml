people:
  react_to_robot: true
