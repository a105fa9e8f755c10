# The Redis backend's autoscaler (in place of ../hpa.yaml): a removed replica
# hands its running jobs back and its finished ones stay in Redis, so scale-down
# is not held back; the default five-minute stabilisation avoids flapping.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: fm2cover
  labels:
    app.kubernetes.io/name: fm2cover
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: fm2cover
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - type: Percent
          value: 50
          periodSeconds: 60
