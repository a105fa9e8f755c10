# More replicas when the planners are busy: planning is CPU-bound, so CPU
# utilisation (of the 1-CPU request) tracks the load. Scale-down is slow,
# because a removed replica takes its finished jobs with it.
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
      stabilizationWindowSeconds: 900
      policies:
        - type: Pods
          value: 1
          periodSeconds: 120
