# Voluntary disruptions (node drains, upgrades) take one replica at a time.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: fm2cover
  labels:
    app.kubernetes.io/name: fm2cover
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: fm2cover
